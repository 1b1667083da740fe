#!/usr/bin/env bash
# docs/RESULTS.md's FrankaSlide and FrankaPickAndPlace runs on one GPU: for each task in TASKS and algorithm in ALGOS,
#   python train.py env=<task> algo=<algo> preset=gpu_fast train.num_seeds=$SEEDS train.total_env_steps=$STEPS
# all started together (under CUDA MPS where it runs) and stopped with SIGINT after RUN_SECONDS; each saves its
# checkpoint then, and the same command on the same warm machine continues them (resume=auto). Prints each run's
# progress table (eval success, mean over the seeds, every few chunks) and puts each run's metrics, config, summary,
# log and its seeds' policies (mjx-push export, msgpack) into $OUT/artifacts.tgz.
#   OUT=<dir> RUN_SECONDS=480 TASKS="slide pick_and_place" ALGOS="sac" bash scripts/gpu/tasks_train.sh
# Needs the project's wheels and warp-lang installed; the first Warp program of a fresh machine builds its kernels.
set -u
OUT=${OUT:-/tmp/out}; RUNS=${RUNS:-/tmp/runs}; RUN_SECONDS=${RUN_SECONDS:-480}
TASKS=${TASKS:-slide pick_and_place}; ALGOS=${ALGOS:-sac}; SEEDS=${SEEDS:-3}; STEPS=${STEPS:-5000000}
EXTRA=${EXTRA:-}
export PYTHONUNBUFFERED=1
n=$(( $(wc -w <<<"$TASKS") * $(wc -w <<<"$ALGOS") ))
export XLA_PYTHON_CLIENT_MEM_FRACTION=${XLA_PYTHON_CLIENT_MEM_FRACTION:-$(python3 -c "print(round(0.9 / $n, 2))")}
mkdir -p "$OUT" "$RUNS"
exec > >(tee -a "$OUT/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
python3 -c "import jax, mujoco, warp; print('jax', jax.__version__, 'mujoco', mujoco.__version__, 'warp', warp.__version__)"
git log -1 --format='commit %h' 2>/dev/null || true
mps=0
if command -v nvidia-cuda-mps-control >/dev/null; then
  export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps_log
  mkdir -p $CUDA_MPS_PIPE_DIRECTORY $CUDA_MPS_LOG_DIRECTORY
  nvidia-cuda-mps-control -d && mps=1 || unset CUDA_MPS_PIPE_DIRECTORY CUDA_MPS_LOG_DIRECTORY
fi
echo "$n runs, MPS $mps, ${RUN_SECONDS} s, memory fraction $XLA_PYTHON_CLIENT_MEM_FRACTION each"
pids=()
for task in $TASKS; do
  for algo in $ALGOS; do
    R=$RUNS/${task}_$algo
    timeout -s INT -k 60 "$RUN_SECONDS" python3 train.py env=$task algo=$algo preset=gpu_fast train.num_seeds=$SEEDS \
      train.total_env_steps=$STEPS checkpoint.every_chunks=0 checkpoint.save_buffer=false $EXTRA \
      hydra.run.dir=$R resume=auto > "$OUT/${task}_$algo.out" 2>&1 &
    pids+=($!)
  done
done
wait "${pids[@]}"
[ $mps = 1 ] && echo quit | nvidia-cuda-mps-control
python3 - "$RUNS" <<'EOF'
import glob, json, os, sys
for run in sorted(glob.glob(os.path.join(sys.argv[1], "*"))):
    try:
        recs = [json.loads(l) for l in open(os.path.join(run, "metrics.jsonl"))]
    except OSError:
        print(f"{os.path.basename(run)}: no metrics"); continue
    print(f"\n{os.path.basename(run)}: {len(recs)} chunks")
    print("| env steps per seed | wall s | eval success (mean of seeds) | std | env steps/s (all seeds) | physics overflows |")
    print("| --- | --- | --- | --- | --- | --- |")
    step = max(1, len(recs) // 12)
    for r in recs[::step] + ([recs[-1]] if (len(recs) - 1) % step else []):
        print(f"| {r['env_steps']:,} | {r.get('wall_s', float('nan')):.0f} | {r.get('eval_success_mean', float('nan')):.3f} "
              f"| {r.get('eval_success_std', float('nan')):.3f} | {r.get('env_steps_per_s', float('nan')):,.0f} "
              f"| {r.get('physics_overflows_mean', 0):g} |")
EOF
for f in "$OUT"/*.out; do echo "== $f"; grep -v "^\[#" "$f" | tail -4; done
for R in "$RUNS"/*; do  # each run's policies (msgpack), from its last checkpoint
  for i in $(seq 0 $((SEEDS - 1))); do
    python3 -m agents export "$R" --seed-index $i --out "$R/policy_s$i.msgpack" > /dev/null 2>&1 || echo "export $R seed $i failed"
  done
done
tar czf "$OUT/artifacts.tgz" -C "$RUNS" --exclude='checkpoints' --exclude='*ckpt*' . 2>/dev/null
ls -la "$OUT"
