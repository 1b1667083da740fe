#!/usr/bin/env bash
# The report dynamics' GPU figures, in parts chosen by PARTS (any of: env kernels variants fidelity gpu_fast table2):
#   env       mjx-push benchmark env for each engine in ENGINES (mjx = MJX-JAX, warp = MJX-Warp), batch 320 to 65,536
#   kernels   the Warp engine's GPU kernels at batch 320 and 65,536 (benchmark env --kernels)
#   variants  the Warp engine at batch 65,536 with other solver settings and CUDA graph modes
#   fidelity  mjx-push fidelity --env.backend warp on all reference transitions, 200 episodes per policy
#   gpu_fast  SAC and TQC (ALGOS) at GPU scale, SEEDS vmapped seeds, until eval success holds at 95 %; exports seed 0
#   table2    mjx-push table2 (resumable: run the part again on the same machine to continue)
# Each part gets what is left of BUDGET seconds; tables go to stdout and $OUT/log.txt, small artefacts (metrics,
# policies, fidelity JSON) to $OUT/artifacts.tgz.
#   OUT=<dir> BUDGET=540 PARTS="env kernels gpu_fast" bash scripts/gpu/report_gpu.sh
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-540}; RUNS=${RUNS:-/tmp/runs}; T2=${T2:-/tmp/table2}; ART=${ART:-/tmp/artifacts}
PARTS=${PARTS:-env kernels gpu_fast}; ENGINES=${ENGINES:-mjx warp}; ALGOS=${ALGOS:-sac tqc}; SEEDS=${SEEDS:-3}
EXTRA=${EXTRA:-}; BATCHES=${BATCHES:-320 1024 4096 16384 65536}
export PYTHONUNBUFFERED=1
start=$(date +%s)
left() { echo $(( BUDGET - ($(date +%s) - start) )); }
cap() { local l; l=$(left); echo $(( l < $1 ? l : $1 )); }
mkdir -p "$OUT" "$RUNS" "$T2" "$ART"
exec > >(tee -a "$OUT/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
python3 -c "import jax, mujoco; print('jax', jax.__version__, 'mujoco', mujoco.__version__, jax.devices())"
python3 -c "import warp; print('warp', warp.__version__)" 2>/dev/null || echo "warp: not installed"
BENCH="python3 -m agents benchmark env --steps 10 --repeats 2"
for part in $PARTS; do
  [ "$(left)" -lt 45 ] && { echo "skipped $part: $(left) s left"; continue; }
  echo "== $part ($(left) s left)"
  case $part in
  env)
    for e in $ENGINES; do timeout "$(cap 300)" $BENCH --env.backend "$e" --batch-sizes $BATCHES; done ;;
  kernels)
    timeout "$(cap 120)" $BENCH --env.backend warp --batch-sizes 320 65536 --kernels 12 ;;
  variants)
    V="timeout $(cap 60) $BENCH --env.backend warp --batch-sizes 65536"
    $V --env.ls_iterations 3; $V --warp-graph-mode jax; $V --warp-graph-mode none ;;
  fidelity)
    timeout "$(cap 240)" python3 -m mjx_push.fidelity --episodes 200 --env.backend warp --json "$ART/fidelity_warp_gpu.json" ;;
  gpu_fast)
    n=$(echo $ALGOS | wc -w)
    for a in $ALGOS; do
      share=$(( $(left) / n )); n=$(( n - 1 ))
      echo "gpu_fast $a: ${share} s"
      [ "$share" -lt 60 ] && break
      timeout -s TERM -k 40 "$share" python3 train.py algo=$a preset=gpu_fast train.num_seeds=$SEEDS \
        train.stop_at_success=0.95 hydra.run.dir="$RUNS/$a" $EXTRA 2>&1 | grep -v "^\[#"
      mkdir -p "$ART/gpu_fast_$a"
      cp "$RUNS/$a"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/gpu_fast_$a/" 2>/dev/null
      python3 -m agents export "$RUNS/$a" --seed-index 0 --out "$ART/gpu_fast_$a/policy.msgpack" 2>&1 | tail -1
    done ;;
  table2)
    l=$(left); echo "table2: ${l} s"
    timeout -s TERM -k 90 "$l" python3 -m agents table2 --out "$T2" --poll 60 $EXTRA 2>&1 | tail -25
    for a in ddpg sac tqc; do
      mkdir -p "$ART/table2_$a"; cp "$T2/$a"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/table2_$a/" 2>/dev/null
    done ;;
  esac
done
tar czf "$OUT/artifacts.tgz" -C "$ART" . 2>/dev/null
echo "done in $(( $(date +%s) - start )) s"
