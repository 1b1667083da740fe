#!/usr/bin/env bash
# One GPU call on the report dynamics, in parts chosen by PARTS (any of: env variants profile gpu_fast table2):
#   env       python3 -m agents benchmark env (mjx-push benchmark env), report and fast dynamics, batch 1,024 to 65,536
#   variants  docs/cpu/physics_variants.py: MJX speed of physics choices at batch 65,536
#   profile   python -m mjx_push.step_profile at batch 16,384 (MJX's stages and collision functions)
#   gpu_fast  SAC and TQC (ALGOS) at GPU scale, 3 vmapped seeds, until eval success holds at 95 %
#   table2    python3 -m agents table2 (mjx-push table2; resumable: run the script again on the same machine to continue)
# Each part gets what is left of BUDGET seconds; tables go to stdout, logs to $OUT.
#   OUT=<dir> BUDGET=540 PARTS="env profile gpu_fast" bash docs/gpu/report_gpu.sh
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-540}; RUNS=${RUNS:-/tmp/runs}; T2=${T2:-/tmp/table2}
PARTS=${PARTS:-env profile gpu_fast}; ALGOS=${ALGOS:-sac tqc}; SEEDS=${SEEDS:-3}; EXTRA=${EXTRA:-}
start=$(date +%s)
left() { echo $(( BUDGET - ($(date +%s) - start) )); }
mkdir -p "$OUT" "$RUNS" "$T2"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/device.txt"
for part in $PARTS; do
  [ "$(left)" -lt 60 ] && { echo "skipped $part: $(left) s left"; continue; }
  case $part in
  env)
    timeout $(( $(left) < 240 ? $(left) : 240 )) python3 -m agents benchmark env --batch-sizes 1024 4096 16384 65536 --steps 10 --repeats 2 2>&1 | tee "$OUT/env_bench.txt"
    timeout 60 python3 -m agents benchmark env --dynamics fast --batch-sizes ${FAST_BATCHES:-65536} --steps 10 --repeats 2 2>&1 | tee -a "$OUT/env_bench.txt" ;;
  variants)
    timeout $(( $(left) < 200 ? $(left) : 200 )) python3 docs/cpu/physics_variants.py --fidelity none --speed 65536 --only ${VARIANTS:-default fingers_condim6 floor_condim3} 2>&1 | tee "$OUT/variants.txt" ;;
  profile)
    timeout $(( $(left) < 150 ? $(left) : 150 )) python3 -m mjx_push.step_profile --batch 16384 --repeats 5 2>&1 | tee "$OUT/step_profile.txt" ;;
  gpu_fast)
    n=$(echo $ALGOS | wc -w)
    for a in $ALGOS; do
      share=$(( $(left) / n )); n=$(( n - 1 ))
      echo "gpu_fast $a: ${share} s"
      [ "$share" -lt 60 ] && break
      timeout -s TERM -k 40 "$share" python3 train.py algo=$a preset=gpu_fast train.num_seeds=$SEEDS \
        train.stop_at_success=0.95 hydra.run.dir="$RUNS/$a" $EXTRA 2>&1 | grep -v "^\[#" > "$OUT/gpu_fast_${a}.log"
      tail -8 "$OUT/gpu_fast_${a}.log"
      cp "$RUNS/$a/metrics.jsonl" "$OUT/gpu_fast_${a}_metrics.jsonl" 2>/dev/null
    done ;;
  table2)
    l=$(left); echo "table2: ${l} s"
    timeout -s TERM -k 90 "$l" python3 -m agents table2 --out "$T2" --poll 60 2>&1 | tee "$OUT/table2.log" | tail -25
    for a in ddpg sac tqc; do cp "$T2/$a/metrics.jsonl" "$OUT/table2_${a}_metrics.jsonl" 2>/dev/null; done ;;
  esac
done
echo "done in $(( $(date +%s) - start )) s"
