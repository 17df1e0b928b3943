#!/bin/bash
# Call 4 (issue 13): the "split" fast-path build (sub-pixel and plain layers in separate shader
# builds: constant operand strides) against the one-build kernel, same run, per layer; then the
# split build tuned per layer (--tune).
source ${COMMON_SH:-.devbin/common.sh}
U="bench denoise --denoise-device gpu --denoiser unet --weights weights/rt_hdr_alb_nrm.tza --iterations 10 --width 1920 --height 1080"
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
for v in "" split; do echo "== [$(el) s] variant '$v'"; HIMALAYA_GPU_UNET_VARIANT=$v timeout 45 $H $U --per-pass; done
echo "== [$(el) s] variant 'split' --tune"; HIMALAYA_GPU_UNET_VARIANT=split timeout 60 $H $U --tune
echo "end at $(el) s"; } 2>&1 | tee $OUT/bench4.log | grep -E "^==|coopmat|total|agree|DISAGREE|rror|end at"
