#!/bin/bash
# device call B: resume the three variants (warm machine), export, quality table through the CLI
source .devbin/common.sh
if [ ! -d $D/results/rt_hdr_alb_nrm ]; then echo "COLD MACHINE: no results; nothing to resume"; exit 3; fi
TL=${TL:-420}
{
for v in rt_hdr_alb_nrm rt_hdr_alb rt_hdr; do
  python3 $TR/train.py --resume $D/results/$v --time-limit $TL > $D/trainB_$v.log 2>&1 &
done; wait
for v in rt_hdr_alb_nrm rt_hdr_alb rt_hdr; do
  tail -2 $D/trainB_$v.log
  python3 $TR/export.py --checkpoint $D/results/$v -o $D/results/$v/$v.tza --provenance $D/results/$v/provenance.json 2>&1 | tail -1
  cp $D/results/$v/checkpoints/$(cat $D/results/$v/checkpoints/latest) $OUT/$v.pth
done
echo "training ended at $(el) s"
mkdir -p $D/w && cp $D/results/*/*.tza $D/w/
python3 .devbin/denoise-table $D/ds --spp 4,16,64 --denoiser atrous --denoiser unet:$D/w --himalaya $H --jobs 8 --csv $D/table.csv > $D/table.md 2>$D/table.err || tail -3 $D/table.err
cat $D/table.md
echo "end at $(el) s"
} 2>&1 | tee $D/callB.log
tar -C $D -czf $OUT/logsB.tgz callB.log table.md table.csv $(cd $D && ls trainB_*.log results/*/*.csv results/*/*.json results/*/*.tza 2>/dev/null) 2>/dev/null
ls -la $OUT
