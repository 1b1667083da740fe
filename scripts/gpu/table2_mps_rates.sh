#!/usr/bin/env bash
# Reproduces docs/BENCHMARKS.md "Table 2 as three processes sharing one GPU": the env steps/s of the
# DDPG, SAC and TQC Table 2 runs (64 envs x 5 seeds, Table 1 settings, train.update_unroll=4) started
# at once, per mode, stopped with SIGINT after SECONDS:
#
#   bash scripts/gpu/table2_mps_rates.sh SECONDS plain mps
#   T2_EXTRA="..." bash scripts/gpu/table2_mps_rates.sh SECONDS mps   # extra overrides for all three
#
# "plain": the three processes time-slice the GPU; "mps": through the CUDA Multi-Process Service,
# whose clients' kernels can run at the same time on different SMs. Prints each process's median env
# steps/s per chunk (from the fourth chunk on) and the sum; each process gets
# XLA_PYTHON_CLIENT_MEM_FRACTION=0.28 of the GPU memory. (python3 -m agents table2 runs the whole table.)
set -u
secs=${1:?seconds per mode}; shift
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_MEM_FRACTION=0.28
for mode in "$@"; do
  if [ "$mode" = mps ]; then
    if ! command -v nvidia-cuda-mps-control >/dev/null; then echo "mps: nvidia-cuda-mps-control not found"; continue; fi
    export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps_log
    mkdir -p $CUDA_MPS_PIPE_DIRECTORY $CUDA_MPS_LOG_DIRECTORY
    nvidia-cuda-mps-control -d || { echo "mps: the daemon did not start"; continue; }
  fi
  pids=()
  for algo in ddpg sac tqc; do
    R=.runs/${mode}_$algo; rm -rf $R; mkdir -p $OUT/${mode}_$algo
    timeout -s INT $secs python3 train.py algo=$algo train.num_envs=64 train.num_seeds=5 train.update_unroll=4 \
      tensorboard=false checkpoint.every_chunks=0 checkpoint.save_buffer=false ${T2_EXTRA:-} hydra.run.dir=$R > $OUT/${mode}_$algo/train.log 2>&1 &
    pids+=($!)
  done
  wait "${pids[@]}"
  [ "$mode" = mps ] && { echo quit | nvidia-cuda-mps-control; unset CUDA_MPS_PIPE_DIRECTORY CUDA_MPS_LOG_DIRECTORY; }
  python3 - "$mode" <<'EOF'
import json, statistics, sys
mode, total = sys.argv[1], 0.0
for algo in ("ddpg", "sac", "tqc"):
    try:
        recs = [json.loads(l) for l in open(f".runs/{mode}_{algo}/metrics.jsonl")]
    except OSError:
        print(f"{mode} {algo}: no metrics"); continue
    rate = statistics.median(r["env_steps_per_s"] for r in recs[3:]) if len(recs) > 4 else float("nan")
    total += rate
    print(f"| {mode} | {algo} | {len(recs)} chunks | {rate:,.0f} env steps/s (median per chunk) |")
print(f"| {mode} | sum | | {total:,.0f} env steps/s |")
EOF
  for algo in ddpg sac tqc; do cp .runs/${mode}_$algo/metrics.jsonl $OUT/${mode}_$algo/ 2>/dev/null; done
done
