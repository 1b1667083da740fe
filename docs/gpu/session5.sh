#!/usr/bin/env bash
# GPU work planned for session 5 (2026-12-14), one part per 10-minute device call. Start each call
# with the wheel install of docs/BENCHMARKS.md (carry .whl) and DEADLINE=$(( $(date +%s) + 585 )).
#   bash docs/gpu/session5.sh perf   # issue 7: update profile (flat optimizer; 5 and 64 seeds), then
#                                    # docs/gpu/table2_mps.sh plain + mps in the time left
#   bash docs/gpu/session3.sh tasks  # issue 9: SAC gpu_fast on slide and pick_and_place, one after the other
#   bash docs/gpu/session5.sh tasks  # the same two runs at once (two processes share the GPU and
#                                    # compile in parallel on the CPU), until DEADLINE: for a short call
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
end=${DEADLINE:-$(( $(date +%s) + 560 ))}
case "${1:-}" in
  perf)
    P="python3 -m agents.profile_update --steps 512 --json $OUT/profile.jsonl --algos sac --unroll 4"
    timeout 70 $P --seeds 5 --label adam_per_array
    timeout 70 $P --seeds 5 --label adam_flat agent.flat_optimizer=true
    timeout 70 $P --seeds 64 --label adam_per_array_64
    timeout 70 $P --seeds 64 --label adam_flat_64 agent.flat_optimizer=true
    secs=$(( (end - $(date +%s) - 20) / 2 ))
    if [ $secs -gt 120 ]; then bash docs/gpu/table2_mps.sh $secs plain mps; else echo "mps: ${secs}s per mode is too little, skipped"; fi ;;
  tasks)
    export XLA_PYTHON_CLIENT_MEM_FRACTION=0.4  # two processes; JAX would preallocate 75% each
    left=$(( end - $(date +%s) - 10 )); pids=()
    for task in slide pick_and_place; do
      R=.runs/${task}_fast; mkdir -p $OUT/${task}_fast
      timeout -s INT $left python3 train.py env=$task algo=sac preset=gpu_fast train.num_seeds=3 \
        train.total_env_steps=20480000 tensorboard=false checkpoint.every_chunks=0 checkpoint.save_buffer=false hydra.run.dir=$R resume=auto \
        > $OUT/${task}_fast/train.log 2>&1 &
      pids+=($!)
    done
    wait "${pids[@]}"
    for task in slide pick_and_place; do
      cp .runs/${task}_fast/{config.json,metrics.jsonl,summary.json} $OUT/${task}_fast/ 2>/dev/null; tail -2 $OUT/${task}_fast/train.log
    done ;;
  *) echo "usage: $0 perf|tasks"; exit 2 ;;
esac
