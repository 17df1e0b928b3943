#!/bin/bash
# Call 7 (issues 15, 13): `bench tonemap` of the compute path, this bundle (2, 4 and 8 pixels per
# invocation: HIMALAYA_TONEMAP_ROWS) against an older one (.devbin/bundle_old.tar.xz, the binary
# before the change), twice each, alternating, in one call; ATROUS=1 adds the GPU atrous of both
# bundles at 1080p per pass and `bench frame --denoise` with the GPU atrous of both; ROUNDS (default 2).
source ${COMMON_SH:-.devbin/common.sh}
mkdir -p /tmp/bo && tar -C /tmp/bo -xJf .devbin/bundle_old.tar.xz
{ nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
for round in $(seq 1 ${ROUNDS:-2}); do
  for b in new4 new8 new old; do
    dir=/tmp/b; [ $b = old ] && dir=/tmp/bo
    rows=${b#new}; [ "$b" = old ] && rows=
    echo "== [$(el) s] $b round $round"
    HIMALAYA_TONEMAP_ROWS=$rows LD_LIBRARY_PATH=$dir/lib timeout 60 $dir/bin/himalaya bench tonemap --tonemap all --dither both --path compute --iterations 50
    [ -n "$ATROUS" ] && [ -z "$rows" ] && LD_LIBRARY_PATH=$dir/lib timeout 40 $dir/bin/himalaya bench denoise --denoise-device gpu --denoiser atrous --iterations 20 --width 1920 --height 1080 --per-pass
  done
done
if [ -n "$ATROUS" ]; then
  for dir in /tmp/b /tmp/bo; do
    echo "== [$(el) s] frame, GPU atrous, $dir"
    LD_LIBRARY_PATH=$dir/lib timeout 60 $dir/bin/himalaya bench frame --scene cornell --width 1920 --height 1080 --frames 250 --denoise --denoiser atrous --denoise-device gpu
  done
fi
echo "end at $(el) s"; } 2>&1 | tee $OUT/call7.log
