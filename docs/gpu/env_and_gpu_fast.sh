#!/usr/bin/env bash
# On one GPU, in one call of at most 10 minutes: the env's speed (report dynamics at batch 4,096 and
# 65,536, fast dynamics at 65,536), then SAC at GPU scale on the report dynamics until evaluation
# success holds at 95 % (preset=gpu_fast, train.stop_at_success=0.95), cut off after BUDGET seconds.
#   OUT=<dir for the figures> BUDGET=560 bash docs/gpu/env_and_gpu_fast.sh
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-560}; RUNS=${RUNS:-/tmp/runs}
start=$(date +%s)
mkdir -p "$OUT" "$RUNS"
timeout 150 python3 -m agents benchmark env --batch-sizes 4096 65536 --steps 20 --repeats 2 2>&1 | tee "$OUT/env_bench.txt"
timeout 60 python3 -m agents benchmark env --dynamics fast --batch-sizes 65536 --steps 20 --repeats 2 2>&1 | tee -a "$OUT/env_bench.txt"
left=$(( BUDGET - ($(date +%s) - start) ))
echo "gpu_fast: ${left} s left in this call"
timeout -s TERM -k 40 "$left" python3 train.py algo=sac preset=gpu_fast train.stop_at_success=0.95 \
  out_dir="$RUNS" 2>&1 | tee "$OUT/gpu_fast_train.log" | grep -v "^\[#" | tail -20
run=$(ls -d "$RUNS"/*/ | head -1)
for f in metrics.jsonl summary.json config.json; do cp "$run/$f" "$OUT/gpu_fast_$f" 2>/dev/null; done
tail -5 "$run/train.log"
