#!/usr/bin/env bash
# On one GPU: the env's speed (report and fast dynamics) and fidelity, then Table 2 at Table 1 settings
# (DDPG, SAC, TQC x 5 seeds x 5e5 env steps, python3 -m agents table2). Stops itself after BUDGET seconds
# (SIGTERM: every run checkpoints its chunk in progress); run it again on the same machine to continue.
#   OUT=<dir for the figures> T2=<table2 dir> BUDGET=530 bash docs/gpu/table2_and_env.sh
set -u
OUT=${OUT:-/tmp/out}; T2=${T2:-/tmp/table2}; BUDGET=${BUDGET:-530}
start=$(date +%s)
mkdir -p "$OUT" "$T2"
if [ ! -f "$T2/.env_done" ]; then
  timeout 130 python3 -m agents benchmark env --batch-sizes 4096 16384 65536 --steps 20 --repeats 2 2>&1 | tee "$OUT/env_bench.txt"
  timeout 60 python3 -m agents benchmark env --dynamics fast --batch-sizes 65536 --steps 20 --repeats 2 2>&1 | tee -a "$OUT/env_bench.txt"
  timeout 100 python3 -m agents fidelity --json "$OUT/fidelity.json" 2>&1 | tee "$OUT/fidelity.txt"
  touch "$T2/.env_done"
fi
left=$(( BUDGET - ($(date +%s) - start) ))
echo "table2: ${left} s left in this call"
timeout -s TERM -k 90 "$left" python3 -m agents table2 --out "$T2" --poll 60 2>&1 | tee "$OUT/table2.log" | tail -25
for a in ddpg sac tqc; do cp "$T2/$a/metrics.jsonl" "$OUT/metrics_$a.jsonl" 2>/dev/null; tail -2 "$T2/$a/train.log" 2>/dev/null; done
ls "$T2"
