#!/bin/bash
# Call 2 (issue 13, then 12): the cooperative-matrix throughput probe (`bench denoise
# --coopmat-peak`: register-only MMAs through VK_NV_ and VK_KHR_cooperative_matrix), the GPU UNet at
# 1080p through each extension in the same run (HIMALAYA_GPU_UNET_COOPMAT; on 2026-12-21 also with
# unoptimized SPIR-V, a build since removed), both per layer, then the
# GPU dataset (DS, 8 shards) for the rest of LIMIT s when at least 120 s remain. Steps as call1.sh.
source ${COMMON_SH:-.devbin/common.sh}
L=${LIMIT:-560}
step() { local t=$1; shift; local left=$(( L - $(el) - 5 )); [ $left -lt 15 ] && { echo "SKIPPED (time): $*"; return; }
  [ $t -gt $left ] && t=$left; echo "== [$(el) s] $*"; timeout $t $LB "$@"; }
LB=$(command -v stdbuf >/dev/null && echo "stdbuf -oL")
W9=weights/rt_hdr_alb_nrm.tza
U="bench denoise --denoise-device gpu --denoiser unet --weights $W9 --iterations 10 --width 1920 --height 1080"
{
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
$H devices | grep -E '^[0-9]|subgroup|cooperative|fast path'
step 40 $H bench denoise --coopmat-peak
for api in nv khr; do step 45 env HIMALAYA_GPU_UNET_COOPMAT=$api $H $U --per-pass; done
echo "benches done at $(el) s"
DS=${DS:-"--scenes 200 --valid 12 --seed 1 --size 384 --ref-spp 4096"}
REM=$(( L - $(el) - ${DS_RESERVE:-15} ))
[ $REM -lt 120 ] && { echo "no dataset phase: $REM s left; end at $(el) s"; exit 0; }
echo "dataset for $REM s: $DS"
for i in $(seq 0 7); do timeout $REM $H dataset -o $D/ds $DS --shard $i/8 > $D/ds_$i.log 2>&1 & done; wait
echo "dataset phase ended at $(el) s: train $(ls $D/ds/train/*.json | wc -l), valid $(ls $D/ds/valid/*.json | wc -l) scenes"
cat $D/ds_*.log | grep -c dropped
grep -h "s, ref" $D/ds_*.log | head -40
du -sh $D/ds
echo "end at $(el) s"
} 2>&1 | tee $OUT/bench2.log
