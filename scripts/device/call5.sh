#!/bin/bash
# Call 5 (issue 13): the split build with the sub-pixel decomposition off (every layer through the
# dense path) tuned per layer at 1080p, and both at 4K.
source ${COMMON_SH:-.devbin/common.sh}
U="bench denoise --denoise-device gpu --denoiser unet --weights weights/rt_hdr_alb_nrm.tza --iterations 10"
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
echo "== [$(el) s] split, SUBPIXEL=0, 1080p --tune"; HIMALAYA_GPU_UNET_VARIANT=split HIMALAYA_GPU_UNET_SUBPIXEL=0 timeout 60 $H $U --width 1920 --height 1080 --tune
echo "== [$(el) s] split, 4K"; HIMALAYA_GPU_UNET_VARIANT=split timeout 45 $H $U --width 3840 --height 2160
echo "== [$(el) s] split, SUBPIXEL=0, 4K"; HIMALAYA_GPU_UNET_VARIANT=split HIMALAYA_GPU_UNET_SUBPIXEL=0 timeout 45 $H $U --width 3840 --height 2160
echo "end at $(el) s"; } 2>&1 | tee $OUT/bench5.log | grep -E "^==|coopmat|agree|DISAGREE|rror|end at"
