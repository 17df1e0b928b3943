source ${COMMON_SH:-.devbin/common.sh}
U="bench denoise --denoise-device gpu --denoiser unet --weights weights/rt_hdr_alb_nrm.tza --iterations 5 --width 1920 --height 1080 --per-pass"
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
for v in "" d1 d2 d3 wpad direct wd; do echo "== [$(el) s] variant '$v'"; HIMALAYA_GPU_UNET_VARIANT=$v timeout 40 $H $U; done
echo "end at $(el) s"; } 2>&1 | tee $OUT/bench3.log | grep -E "^==|coopmat|total|agree|DISAGREE|rror|end at"
