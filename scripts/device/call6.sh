#!/bin/bash
# Call 6 (issue 13): the default build as shipped (split builds, no sub-pixel, the new rule) at
# 1080p and 4K, and the frame times with the GPU UNet in the frame (enough frames for the first
# denoise's pipeline creation to finish inside the run).
source ${COMMON_SH:-.devbin/common.sh}
W9=weights/rt_hdr_alb_nrm.tza
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
echo "== [$(el) s] unet 1080p + 4K"; timeout 60 $H bench denoise --denoise-device gpu --denoiser unet --weights $W9 --iterations 10
echo "== [$(el) s] frame, GPU unet"; timeout 60 $H bench frame --scene cornell --width 1920 --height 1080 --frames 250 --denoise --denoiser unet --weights $W9 --denoise-device gpu
echo "== [$(el) s] frame, GPU unet fast (acc16)"; HIMALAYA_GPU_UNET_KERNEL=coopmat-acc16 timeout 60 $H bench frame --scene cornell --width 1920 --height 1080 --frames 250 --denoise --denoiser unet --weights $W9 --denoise-device gpu
echo "end at $(el) s"; } 2>&1 | tee $OUT/bench7.log | grep -vE "^  gpu unet"
