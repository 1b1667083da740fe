#!/usr/bin/env bash
# Next GPU session (planned 2026-12-14, not run yet). One part per 10-minute device call:
#   bash docs/gpu/session3.sh tqc     # TQC's full Table 2 run (~7 min), then the update-step profile (~90 s)
#   bash docs/gpu/session3.sh noise   # SAC at Table 1 with / without the report's N(0, 0.2^2) action noise, 5 + 5 seeds
#   bash docs/gpu/session3.sh tasks   # SAC preset=gpu_fast on FrankaSlide and FrankaPickAndPlace (issue 9)
# Start each call with the wheel install of docs/BENCHMARKS.md (carry .whl) and DEADLINE=$(( $(date +%s) + 585 )).
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
T1="train.update_unroll=4"
case "${1:-}" in
  tqc)  # TQC's Table 2 run first (it leaves 100 s), then the update-step profile
    DEADLINE=$(( ${DEADLINE:-$(( $(date +%s) + 560 ))} - 100 )) bash docs/gpu/table2.sh table2_tqc algo=tqc $T1
    P="python3 -m agents.profile_update --steps 512 --json $OUT/profile.jsonl --algos sac --seeds 5 --unroll 4 --trace"
    timeout 30 $P --label update_metrics_mean
    timeout 30 $P --label update_metrics_last train.update_metrics=last
    timeout 30 $P --matmul-precision bfloat16 --label update_metrics_last_bf16 train.update_metrics=last ;;
  noise)
    bash docs/gpu/table2.sh sac_noise algo=sac $T1 train.num_seeds=10 \
      'sweep.exploration_noise=[0,0,0,0,0,0.2,0.2,0.2,0.2,0.2]' ;;
  tasks)  # half of the call each: slide, then pick-and-place (SAC, preset=gpu_fast, 3 seeds)
    end=${DEADLINE:-$(( $(date +%s) + 560 ))}
    for task in slide pick_and_place; do
      R=.runs/${task}_fast; mkdir -p $OUT/${task}_fast
      left=$(( end - $(date +%s) )); [ $task = slide ] && left=$(( left / 2 ))
      timeout -s INT $left python3 train.py env=$task algo=sac preset=gpu_fast train.num_seeds=3 \
        tensorboard=false checkpoint.every_chunks=0 hydra.run.dir=$R > $OUT/${task}_fast/train.log 2>&1
      cp $R/config.json $R/metrics.jsonl $R/summary.json $OUT/${task}_fast/ 2>/dev/null; tail -2 $OUT/${task}_fast/train.log
    done ;;
  *) echo "usage: $0 tqc|noise|tasks"; exit 2 ;;
esac
