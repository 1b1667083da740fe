#!/usr/bin/env bash
# GPU work planned in session 6 (2026-12-14) for the next session (issue 7: Table 2 in under 10 min).
# Start each call with the wheel install of docs/BENCHMARKS.md and DEADLINE=$(( $(date +%s) + 585 )).
#   bash docs/gpu/session6.sh warm    # carry [".whl"]: the compile cache on the GPU. Each Table 2 program
#                                     # (DDPG, SAC, TQC; 64 envs x 5 seeds) compiled cold, alone, then again
#                                     # from the cache; the cache comes back as $OUT/xla_cache (the compile
#                                     # key does not depend on train.total_env_steps: checked on the CPU)
#   bash docs/gpu/session6.sh table2  # carry [".whl", ".xla_cache"] (copy $OUT/xla_cache there first): the
#                                     # whole Table 2 as three processes under MPS, to the end, from that cache;
#                                     # prints the wall-clock from the first start to the last end
# Session 6 measured the same MPS setup without a cache: 14.4k env steps/s summed, compile 160-176 s,
# ~12.1-12.5 min projected for the whole Table 2 (docs/BENCHMARKS.md). Both parts use
# train.update_metrics=last (+7.9% update rate on an H100, session 4), which changes only what is logged.
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
end=${DEADLINE:-$(( $(date +%s) + 560 ))}
ALGOS=${ALGOS:-ddpg sac tqc}; STEPS=${STEPS:-5952}  # (a CPU check of the script: ALGOS=sac STEPS=800 T2=preset=cpu_smoke)
T2="${T2:-train.num_envs=64 train.num_seeds=5 train.update_unroll=4 train.update_metrics=last} tensorboard=false"
T2="$T2 checkpoint.every_chunks=0 checkpoint.save_buffer=false"
case "${1:-}" in
  warm)
    C=/tmp/xla_cache; rm -rf $C
    for pass in cold cached; do
      for algo in $ALGOS; do
        [ $(( end - $(date +%s) )) -lt 90 ] && { echo "$pass $algo: too little time left, skipped"; continue; }
        rm -rf /tmp/warm_${pass}_$algo
        timeout 200 python3 train.py algo=$algo $T2 train.total_env_steps=$STEPS compile_cache=$C \
          hydra.run.dir=/tmp/warm_${pass}_$algo > $OUT/warm_${pass}_$algo.log 2>&1; rc=$?
        echo "| $pass | $algo | $(grep -o 'compile+prefill [0-9.]*s' $OUT/warm_${pass}_$algo.log) | rc=$rc |"
      done
    done
    du -sh $C; ls $C | sed 's/-[0-9a-f]*-cache$//' | sort | uniq -c
    cp -r $C $OUT/xla_cache ;;
  table2)
    C=$PWD/.xla_cache; [ -d $C ] && echo "cache: $(du -sh $C | cut -f1) carried" || echo "cache: none carried (cold compile)"
    export XLA_PYTHON_CLIENT_MEM_FRACTION=0.28 CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps_log
    mkdir -p $CUDA_MPS_PIPE_DIRECTORY $CUDA_MPS_LOG_DIRECTORY
    nvidia-cuda-mps-control -d || { echo "mps: the daemon did not start"; exit 1; }
    start=$(date +%s); left=$(( end - start - 15 )); pids=()
    for algo in $ALGOS; do
      R=.runs/t2mps_$algo; rm -rf $R; mkdir -p $OUT/t2mps_$algo
      ( timeout -s INT $left python3 train.py algo=$algo $T2 compile_cache=$C hydra.run.dir=$R \
          > $OUT/t2mps_$algo/train.log 2>&1; rc=$?; echo "$algo ended at +$(( $(date +%s) - start )) s rc=$rc" ) &
      pids+=($!)
    done
    wait "${pids[@]}"
    echo "whole Table 2: $(( $(date +%s) - start )) s from the first start to the last end"
    echo quit | nvidia-cuda-mps-control
    for algo in $ALGOS; do
      R=.runs/t2mps_$algo; cp $R/config.json $R/metrics.jsonl $R/summary.json $OUT/t2mps_$algo/ 2>/dev/null
      grep -o 'compile+prefill [0-9.]*s' $OUT/t2mps_$algo/train.log; tail -1 $OUT/t2mps_$algo/train.log
    done ;;
  *) echo "usage: $0 warm|table2"; exit 2 ;;
esac
