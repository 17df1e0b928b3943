#!/bin/bash
# Device call B, on the still-warm machine of call A (train.sh): tonemap bench while the GPU is idle
# (optional, TM=1: tonemap and GPU UNet benches), then --resume of the better of the two 9-input runs (last validation PSNR) and of
# the 6- and 3-input runs for TL seconds, export (the 9-input winner as rt_hdr_alb_nrm.tza), and the
# validation table through the CLI.
source ${COMMON_SH:-.devbin/common.sh}
if [ ! -d $D/results/rt_hdr_alb_nrm ]; then echo "COLD MACHINE: no results; nothing to resume"; exit 3; fi
TL=${TL:-400}
last_psnr() { tail -n 1 $D/results/$1/valid.csv | cut -d, -f5; }
{
if [ -n "$TM" ]; then
  timeout 100 $H bench tonemap --tonemap all --dither both --iterations 50 > $OUT/tm.log 2>&1
  timeout 30 $H bench tonemap --tonemap aces --dither on --auto-exposure --iterations 50 >> $OUT/tm.log 2>&1
  echo "tonemap bench ended at $(el) s"; TL=$(( TL - $(el) ))
fi
NINE=rt_hdr_alb_nrm
if [ -d $D/results/rt_hdr_alb_nrm_lr4 ]; then
  a=$(last_psnr rt_hdr_alb_nrm); b=$(last_psnr rt_hdr_alb_nrm_lr4)
  echo "9-input validation PSNR: max_lr 5e-5 $a dB, 2e-4 $b dB"
  python3 -c "import sys; sys.exit(0 if float('$b') > float('$a') else 1)" && NINE=rt_hdr_alb_nrm_lr4
fi
echo "resuming $NINE rt_hdr_alb rt_hdr for $TL s"
for v in $NINE rt_hdr_alb rt_hdr; do
  python3 $TR/train.py --resume $D/results/$v --time-limit $TL > $D/trainB_$v.log 2>&1 &
done; wait
mkdir -p $D/w && cp weights/rt_hdr_alb_nrm.tza $D/w/shipped_rt_hdr_alb_nrm.tza
for v in $NINE rt_hdr_alb rt_hdr; do
  tail -n 2 $D/trainB_$v.log
  n=$v; [ $v = $NINE ] && n=rt_hdr_alb_nrm
  python3 $TR/export.py --checkpoint $D/results/$v -o $D/w/$n.tza --provenance $D/w/$n.json 2>&1 | tail -n 1
  cp $D/results/$v/checkpoints/$(cat $D/results/$v/checkpoints/latest) $OUT/$n.pth
done
echo "training ended at $(el) s"
timeout ${EVAL_TIME:-70} python3 .devbin/denoise-table $D/ds --spp 4,16,64 --denoiser atrous --denoiser unet:$D/w/shipped_rt_hdr_alb_nrm.tza --denoiser unet:$D/w/rt_hdr_alb_nrm.tza --himalaya $H --jobs 8 --csv $D/table.csv > $D/table.md 2>$D/table.err || tail -n 3 $D/table.err
cat $D/table.md
if [ -n "$TM" ]; then  # the render thread with the trained UNet every 16 samples, GPU stage vs CPU worker
  for dev in gpu cpu; do
    timeout 40 $H bench frame --scene cornell --width 1920 --height 1080 --denoise --denoiser unet --weights $D/w/rt_hdr_alb_nrm.tza --denoise-device $dev >> $OUT/tm.log 2>&1
  done
fi
echo "end at $(el) s"
} 2>&1 | tee $D/callB.log
tar -C $D -czf $OUT/logsB.tgz callB.log table.md table.csv $(cd $D && ls trainB_*.log w/* results/*/*.csv results/*/*.json 2>/dev/null) 2>/dev/null
ls -la $OUT
