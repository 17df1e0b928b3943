#!/bin/bash
# device call: issue 15 tonemap bench (tonemap branch binary), dataset render speed, trainer smoke + steps/s
source .devbin/common.sh
{
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader
mkdir -p /tmp/t && tar -C /tmp/t -xJf .devbin/tm/bundle.tar.xz
LD_LIBRARY_PATH=/tmp/t/lib timeout 40 /tmp/t/bin/himalaya bench tonemap --tonemap all --dither both --iterations 50 > $OUT/tm.log 2>&1
LD_LIBRARY_PATH=/tmp/t/lib timeout 15 /tmp/t/bin/himalaya bench tonemap --tonemap aces --dither on --auto-exposure --iterations 50 >> $OUT/tm.log 2>&1
echo "tonemap done at $(el) s"
for i in 0 1 2 3; do timeout 40 $H dataset -o $D/ds --scenes 16 --valid 4 --seed 1 --size 384 --ref-spp 4096 --shard $i/4 > $D/ds_$i.log 2>&1 & done; wait
cat $D/ds_*.log
echo "dataset done at $(el) s"
timeout 75 python3 $TR/smoke.py /tmp/smoke --bench-steps 60 2>&1 | grep -v "^\[\|^\$" | tail -25
echo "end at $(el) s"
} 2>&1 | tee $OUT/measure.log
