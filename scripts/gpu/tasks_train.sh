#!/usr/bin/env bash
# docs/RESULTS.md's FrankaSlide and FrankaPickAndPlace runs on one GPU: for each task in TASKS and algorithm in ALGOS,
#   python train.py env=<task> algo=<algo> preset=gpu_fast train.num_seeds=$SEEDS train.total_env_steps=$STEPS
# all started once under CUDA MPS (where it runs), each in a session of its own, so that they train on across calls
# of at most 10 minutes on one warm machine (the device may end the launcher when a call returns; the runs go on).
# Each call watches them for up to BUDGET seconds and brings back what there is so far in $OUT/runs.tgz: each run's
# metrics.jsonl, config.json, summary.json, train.log, its stdout, and its newest checkpoint (checkpoint.save_buffer
# off: the agents' state only; `mjx-push export <run> --seed-index i` makes a seed's policy from it). STOP=1 sends
# the runs SIGINT first (each saves a checkpoint and ends) and brings back their last state.
#   OUT=<dir> BUDGET=560 COMMIT=<hash> bash scripts/gpu/tasks_train.sh [overrides for every run]
#   OUT=<dir> STOP=1 bash scripts/gpu/tasks_train.sh
# Needs the project's wheels and warp-lang installed; the first Warp program of a fresh machine builds its kernels.
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-560}; CODE=${CODE:-/tmp/code}; RUNS=${RUNS:-/tmp/task_runs}
TASKS=${TASKS:-slide pick_and_place}; ALGOS=${ALGOS:-sac tqc}; SEEDS=${SEEDS:-3}; STEPS=${STEPS:-5000000}
STOP=${STOP:-0}
export PYTHONUNBUFFERED=1
start=$(date +%s)
mkdir -p "$OUT" "$RUNS"
exec > >(tee -a "$OUT/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
training() { pgrep -f "train.py .*hydra.run.dir=$RUNS/" > /dev/null; }
if [ "$STOP" = 0 ] && ! training && [ ! -f "$RUNS/launched" ]; then
  if [ ! -d "$CODE" ]; then
    mkdir -p "$CODE" && tar cf - --exclude=./.whl --exclude=./.warp --exclude=./.git --exclude=./runs . | tar xf - -C "$CODE"
    echo "${COMMIT:-unknown}" > "$CODE/COMMIT"
  fi
  (cd "$CODE" && python3 -c "import jax, mujoco, warp; print('jax', jax.__version__, 'mujoco', mujoco.__version__, \
'warp', warp.__version__, jax.devices())")
  n=$(( $(wc -w <<<"$TASKS") * $(wc -w <<<"$ALGOS") ))
  export XLA_PYTHON_CLIENT_MEM_FRACTION=${XLA_PYTHON_CLIENT_MEM_FRACTION:-$(python3 -c "print(round(0.9 / $n, 2))")}
  if command -v nvidia-cuda-mps-control >/dev/null; then
    export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps_log
    mkdir -p $CUDA_MPS_PIPE_DIRECTORY $CUDA_MPS_LOG_DIRECTORY
    setsid nvidia-cuda-mps-control -d || unset CUDA_MPS_PIPE_DIRECTORY CUDA_MPS_LOG_DIRECTORY
  fi
  echo "starting $n runs (code of commit $(cat "$CODE/COMMIT")), MPS ${CUDA_MPS_PIPE_DIRECTORY:-off}, memory" \
    "fraction $XLA_PYTHON_CLIENT_MEM_FRACTION each, overrides: $*"
  for task in $TASKS; do for algo in $ALGOS; do
    (cd "$CODE" && setsid python3 train.py env=$task algo=$algo preset=gpu_fast train.num_seeds=$SEEDS \
      train.total_env_steps=$STEPS checkpoint.every_chunks=5 checkpoint.save_buffer=false "$@" \
      hydra.run.dir=$RUNS/${task}_$algo resume=auto > "$RUNS/${task}_$algo.out" 2>&1 < /dev/null &)
  done; done
  touch "$RUNS/launched"
  sleep 5
fi
progress() { for f in "$RUNS"/*.out; do
  echo "  $(basename "$f" .out): $(tail -c 400 "$f" | tr '\r' '\n' | grep -v '^$' | tail -1 | cut -c1-150)"; done; }
if [ "$STOP" = 1 ]; then
  pkill -INT -f "train.py .*hydra.run.dir=$RUNS/" && echo "SIGINT sent"
  for _ in $(seq 60); do training || break; sleep 5; done
  [ -n "${CUDA_MPS_PIPE_DIRECTORY:-}" ] || export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe
  echo quit | nvidia-cuda-mps-control 2>/dev/null
else
  while training && [ $(( $(date +%s) - start )) -lt "$BUDGET" ]; do sleep 30; progress; done
fi
training && echo "still training after this call's $(( $(date +%s) - start )) s" || echo "no run is training"
python3 - "$RUNS" <<'EOF'
import glob, json, os, sys
for run in sorted(glob.glob(os.path.join(sys.argv[1], "*/"))):
    try:
        recs = [json.loads(l) for l in open(os.path.join(run, "metrics.jsonl"))]
    except OSError:
        print(f"{run}: no metrics"); continue
    if not recs:
        continue
    print(f"\n{os.path.basename(run.rstrip('/'))}: {len(recs)} chunks")
    print("| env steps per seed | wall s | eval success (mean of seeds) | per seed | env steps/s (all seeds) |")
    print("| --- | --- | --- | --- | --- |")
    step = max(1, len(recs) // 10)
    for r in recs[::step] + ([recs[-1]] if (len(recs) - 1) % step else []):
        per = " ".join(f"{x:.2f}" for x in r.get("eval_success", []) or [])
        print(f"| {r['env_steps']:,} | {r.get('wall_s', float('nan')):.0f} | {r.get('eval_success_mean', float('nan')):.3f} "
              f"| {per} | {r.get('env_steps_per_s', float('nan')):,.0f} |")
EOF
files=$(cd "$RUNS" && ls -d */metrics.jsonl */config.json */summary.json */train.log ./*.out 2>/dev/null)
for R in "$RUNS"/*/; do  # the newest checkpoint of each run
  c=$(ls -d "$R"checkpoints/* 2>/dev/null | sort -V | tail -1)
  [ -n "$c" ] && files="$files ${c#"$RUNS"/}"
done
(cd "$RUNS" && tar czf "$OUT/runs.tgz" $files)
ls -la "$OUT"
echo "call done in $(( $(date +%s) - start )) s"
