#!/bin/bash
# Device run (docs/training.md, "Running on the GPU machine"): tonemap bench of a second bundle
# (optional), this bundle's GPU UNet bench (BENCH=1), dataset in 8 shards,
# preprocess, a throughput probe, then the training runs of RUNS concurrently with a schedule
# sized to the time left, export, and the validation table.
# Copy to .devbin/ with the bundle (scripts/device-bundle), training/ and scripts/denoise-table.
source ${COMMON_SH:-.devbin/common.sh}
{
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
python3 -c 'import torch, numpy; print("torch", torch.__version__, torch.cuda.is_available(), "numpy", numpy.__version__)'
if [ -z "$SKIP_TM" ] && [ -f .devbin/tm/bundle.tar.xz ]; then  # the tonemap branch's bench (issue 15), GPU otherwise idle
  mkdir -p /tmp/t && tar -C /tmp/t -xJf .devbin/tm/bundle.tar.xz
  LD_LIBRARY_PATH=/tmp/t/lib /tmp/t/bin/himalaya bench tonemap --tonemap all --dither both --iterations 50 > $OUT/tm.log 2>&1
  LD_LIBRARY_PATH=/tmp/t/lib /tmp/t/bin/himalaya bench tonemap --tonemap aces --dither on --auto-exposure --iterations 50 >> $OUT/tm.log 2>&1
  echo "tonemap bench done at $(el) s"
fi
if [ -n "$BENCH" ]; then  # the GPU UNet's kernels while the GPU is idle (issue 13; resume.sh TM=1 has the rest)
  timeout 75 $H bench denoise --denoise-device gpu --denoiser unet --synthetic-weights unet --iterations 10 > $OUT/bench.log 2>&1
  echo "benches done at $(el) s"
fi
DS=${DS:-"--scenes 120 --valid 12 --seed 1 --size 384 --ref-spp 4096"}
N0=$(ls $D/ds/train/*.json 2>/dev/null | wc -l)
[ -z "$DS_TIME" ] && [ "$N0" -ge ${WARM_SCENES:-60} ] && DS_TIME=${DS_TIME_WARM:-30}
echo "dataset: $DS ($N0 training scenes already here: ${DS_TIME:-100} s more)"
for i in $(seq 0 7); do timeout ${DS_TIME:-100} $H dataset -o $D/ds $DS --shard $i/8 > $D/ds_$i.log 2>&1 & done; wait
echo "dataset phase ended at $(el) s: train $(ls $D/ds/train/*.json | wc -l), valid $(ls $D/ds/valid/*.json | wc -l) scenes"
cat $D/ds_*.log | grep -c dropped
[ -n "$DS_ONLY" ] && { du -sh $D/ds; echo "DS_ONLY: dataset only, end at $(el) s"; exit 0; }
python3 - <<'PY'
import glob, os
for split in ("train", "valid"):
    d = "/tmp/data/ds/" + split
    for b in sorted({"_".join(os.path.basename(p).split("_")[:2]) for p in glob.glob(d + "/scene_*.exr")}):
        if not os.path.exists(os.path.join(d, b + ".json")):
            for p in glob.glob(os.path.join(d, b + "_*.exr")):
                os.remove(p)
            print("removed unfinished", split, b)
PY
du -sh $D/ds
python3 $TR/preprocess.py $D/ds $D/pre --jobs 16 2>&1 | tail -4
echo "preprocess ended at $(el) s"
COMMON=${TRAIN_COMMON:-"--data $D/pre --valid-tile 384 --batch 16 --checkpoint-every 200"}
# Four runs at once: 9 inputs at OIDN's max_lr (3.125e-6 x batch = 5e-5) and at 4x (2e-4, for a
# budget of minutes instead of 2000 epochs: the validation PSNR decides), 6 and 3 inputs at 4x.
RUNS=${RUNS:-"rt_hdr_alb_nrm:hdr,alb,nrm: rt_hdr_alb_nrm_lr4:hdr,alb,nrm:2e-4 rt_hdr_alb:hdr,alb:2e-4 rt_hdr:hdr:2e-4"}
for r in $RUNS; do IFS=: read n v lr init <<< "$r"
  python3 $TR/train.py $COMMON --features $v ${lr:+--lr $lr} ${init:+--init $init} --steps 1000000 --stop-after 40 --log-every 10 --results-dir /tmp/probe --name $n --valid none > /tmp/probe_$n.log 2>&1 &
done; wait
tail -n 1 /tmp/probe_*.log
echo "probe ended at $(el) s"
REM=$(( ${LIMIT:-480} - $(el) - ${RESERVE:-85} ))
for r in $RUNS; do IFS=: read n v lr init <<< "$r"
  RATE=$(grep -o '[0-9.]* steps/s' /tmp/probe_$n.log | tail -1 | cut -d' ' -f1)
  STEPS=$(python3 -c "print(int($RATE * $REM * 0.85))")
  echo "$n: $RATE steps/s -> --steps $STEPS in $REM s"
  python3 $TR/train.py $COMMON --name $n --features $v ${lr:+--lr $lr} ${init:+--init $init} --steps $STEPS --time-limit $REM --results-dir $D/results > $D/train_$n.log 2>&1 &
done; wait
for r in $RUNS; do IFS=: read n v lr init <<< "$r"
  tail -n 2 $D/train_$n.log
  python3 $TR/export.py --checkpoint $D/results/$n -o $D/results/$n/$n.tza --provenance $D/results/$n/provenance.json 2>&1 | tail -n 1
  cp $D/results/$n/checkpoints/$(cat $D/results/$n/checkpoints/latest) $OUT/$n.pth
done
echo "training ended at $(el) s"
mkdir -p $D/w
R=$D/results
cp weights/rt_hdr_alb_nrm.tza $D/w/shipped_rt_hdr_alb_nrm.tza  # the shipped weights on the same split
TABLE="--denoiser unet:$D/w/shipped_rt_hdr_alb_nrm.tza"  # and the 9-input runs (the images carry albedo and normal)
for r in $RUNS; do IFS=: read n v lr init <<< "$r"; [ "$v" = hdr,alb,nrm ] && TABLE="$TABLE --denoiser unet:$R/$n/$n.tza"; done
timeout ${EVAL_TIME:-70} python3 .devbin/denoise-table $D/ds --spp 4,16,64 --denoiser atrous $TABLE --himalaya $H --jobs 8 --csv $D/table.csv > $D/table.md 2>$D/table.err || tail -n 3 $D/table.err
cat $D/table.md
echo "end at $(el) s"
} 2>&1 | tee $D/callA.log
tar -C $D -czf $OUT/logsA.tgz callA.log ds_0.log table.md table.csv $(cd $D && ls train_*.log) $(cd $D && ls results/*/*.csv results/*/*.json results/*/*.tza 2>/dev/null) 2>/dev/null
ls -la $OUT
