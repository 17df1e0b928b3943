#!/bin/bash
# Call 1: the benchmarks (issues 13, 15) in priority order inside LIMIT s (each step's timeout is cut
# to what is left; a step with under 15 s left is skipped), then the GPU dataset (issue 12) for the
# rest when at least 120 s remain.
source ${COMMON_SH:-.devbin/common.sh}
L=${LIMIT:-560}
step() { local t=$1; shift; local left=$(( L - $(el) - 5 )); [ $left -lt 15 ] && { echo "SKIPPED (time): $*"; return; }
  [ $t -gt $left ] && t=$left; echo "== [$(el) s] $*"; timeout $t $LB "$@"; }
LB=$(command -v stdbuf >/dev/null && echo "stdbuf -oL")  # a step cut short keeps the lines it printed
W9=weights/rt_hdr_alb_nrm.tza
{
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
$H devices | grep -E '^[0-9]|subgroup|cooperative'
step 60 $H bench denoise --denoise-device gpu --denoiser unet --weights $W9 --iterations 10 --width 1920 --height 1080 --tune
step 40 env HIMALAYA_GPU_UNET_SUBPIXEL=0 $H bench denoise --denoise-device gpu --denoiser unet --weights $W9 --iterations 10 --width 1920 --height 1080
step 90 $H bench denoise --denoise-device gpu --denoiser unet --synthetic-weights unet --iterations 10 --per-pass
step 100 $H bench tonemap --tonemap all --dither both --iterations 50
step 30 $H bench tonemap --tonemap aces --dither on --auto-exposure --iterations 50
step 40 $H bench denoise --denoise-device gpu --denoiser atrous --iterations 10 --per-pass --width 1920 --height 1080
step 50 env HIMALAYA_GPU_UNET_KERNEL=coopmat $H bench frame --scene cornell --width 1920 --height 1080 --frames 60 --denoise --denoiser unet --weights $W9 --denoise-device gpu
step 50 env HIMALAYA_GPU_UNET_KERNEL=portable $H bench frame --scene cornell --width 1920 --height 1080 --frames 60 --denoise --denoiser unet --weights $W9 --denoise-device gpu
step 50 $H bench frame --scene cornell --width 1920 --height 1080 --frames 60 --denoise --denoiser unet --weights $W9 --denoise-device cpu
step 50 $H bench denoise --denoise-device gpu --denoiser unet --synthetic-weights unet_small --iterations 10 --width 1920 --height 1080
step 50 $H bench denoise --denoise-device gpu --denoiser unet --synthetic-weights unet_large --iterations 10 --width 1920 --height 1080
step 60 $H bench denoise --denoise-device cpu --denoiser unet --synthetic-weights unet --width 1920 --height 1080 --per-pass
step 40 $H bench denoise --denoise-device cpu --denoiser unet --synthetic-weights unet --width 960 --height 540 --threads 1 --per-pass
step 60 env HIMALAYA_UNET_LAYOUT=blocked $H bench denoise --denoise-device cpu --denoiser unet --synthetic-weights unet --width 1920 --height 1080 --per-pass
echo "benches done at $(el) s"
DS=${DS:-"--scenes 120 --valid 12 --seed 1 --size 384 --ref-spp 4096"}
REM=$(( L - $(el) - 10 ))
[ $REM -lt 120 ] && { echo "no dataset phase: $REM s left; end at $(el) s"; exit 0; }
echo "dataset for $REM s: $DS"
for i in $(seq 0 7); do timeout $REM $H dataset -o $D/ds $DS --shard $i/8 > $D/ds_$i.log 2>&1 & done; wait
echo "dataset phase ended at $(el) s: train $(ls $D/ds/train/*.json | wc -l), valid $(ls $D/ds/valid/*.json | wc -l) scenes"
tail -n 3 $D/ds_0.log
echo "end at $(el) s"
} 2>&1 | tee $OUT/bench.log
