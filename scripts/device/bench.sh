#!/bin/bash
# Device call, benchmarks only (docs/performance.md): tonemap per operator and dither (issue 15),
# the GPU UNet and the GPU atrous alone, render-thread frame times with the UNet every 16 samples as
# the frame's GPU stage and as the CPU worker (issue 13), and the dataset's speed (issue 12).
# Copy to .devbin/ with the bundle and training/. SHORT=1: tonemap and the GPU filters alone only;
# FILTERS=1: the GPU UNet (unet) and the GPU atrous only.
source ${COMMON_SH:-.devbin/common.sh}
{
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
$H devices | grep -E '^[0-9]|subgroup|cooperative'
timeout 90 $H bench denoise --denoise-device gpu --denoiser unet --synthetic-weights unet --iterations 10
[ -z "$FILTERS" ] && timeout 40 $H bench denoise --denoise-device gpu --denoiser unet --synthetic-weights unet_small --iterations 10 --width 1920 --height 1080
echo "gpu unet done at $(el) s"
timeout 40 $H bench denoise --denoise-device gpu --denoiser atrous --iterations 10
echo "gpu atrous done at $(el) s"
[ -n "$FILTERS" ] && { echo "end at $(el) s"; exit 0; }
timeout ${TM_TIME:-100} $H bench tonemap --tonemap all --dither both --iterations 50
timeout 30 $H bench tonemap --tonemap aces --dither on --auto-exposure --iterations 50
echo "tonemap done at $(el) s"
if [ -z "$SHORT" ]; then
python3 $TR/export.py --random-init --model unet --features hdr,alb,nrm --seed 1 -o /tmp/w.tza | tail -n 1
for dev in gpu cpu; do
  timeout 50 $H bench frame --scene cornell --width 1920 --height 1080 --frames 60 --denoise --denoiser unet --weights /tmp/w.tza --denoise-device $dev
done
echo "frame benches done at $(el) s"
timeout 40 $H dataset -o /tmp/dsb --scenes 2 --valid 1 --seed 9 --size 384 --ref-spp 4096
fi
echo "end at $(el) s"
} 2>&1 | tee $OUT/bench.log
