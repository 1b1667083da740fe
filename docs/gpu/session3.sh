#!/usr/bin/env bash
# GPU work planned for session 3 (2026-12-14). One part per 10-minute device call:
#   bash docs/gpu/session3.sh tqc      # TQC's full Table 2 run alone (measured on an H200: 72 s compile + 465 s
#                                      # for 94.7% of the steps, so it needs a whole call)
#   bash docs/gpu/session3.sh profile  # update-step profile: update_metrics mean / last, bf16 (~4 min)
#   bash docs/gpu/session3.sh noise    # SAC at Table 1 with / without the report's N(0, 0.2^2) action noise, 5 + 5 seeds
#   bash docs/gpu/session3.sh tasks    # SAC preset=gpu_fast on FrankaSlide and FrankaPickAndPlace (issue 9)
#   bash docs/gpu/session3.sh sac_lag  # SAC +-action noise, SAC with 1 critic, TQC dropping 12: 2e5 steps each
# Start each call with the wheel install of docs/BENCHMARKS.md (carry .whl) and DEADLINE=$(( $(date +%s) + 585 )).
# Session 3 ran only a first "tqc" (then with the profile after it, which its 30 s limits cut off):
# it stopped at chunk 237 of 251, and its run directory was gone at the next call, so do not count
# on .runs/ surviving between calls.
# Session 4 (2026-12-14): tqc ran to the end alone in one call (RUNS=/tmp/runs, H100, 459 s), then
# profile_quick's 5-seed rows; the tasks call that followed lost its machine mid-run. tasks now runs
# without gpu_fast's 1.6M-step cap (each task stops at its share of the call).
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
T1="train.update_unroll=4"
case "${1:-}" in
  tqc)
    bash docs/gpu/table2.sh table2_tqc algo=tqc $T1 ;;
  profile)  # session 4: 5 and 64 seeds each (issue 7's 100k target is summed over vmapped seeds)
    P="python3 -m agents.profile_update --steps 512 --json $OUT/profile.jsonl --algos sac --seeds 5 64 --unroll 4"
    timeout 120 $P --label update_metrics_mean
    timeout 120 $P --label update_metrics_last train.update_metrics=last
    timeout 120 $P --matmul-precision bfloat16 --label update_metrics_last_bf16 train.update_metrics=last ;;
  profile_quick)  # what is left of a call after tqc: mean and last only, half of the time left each
    left=$(( ${DEADLINE:-$(( $(date +%s) + 200 ))} - $(date +%s) - 5 )); [ $left -lt 60 ] && { echo "profile_quick: ${left}s left, skipped"; exit 0; }
    P="python3 -m agents.profile_update --steps 512 --json $OUT/profile.jsonl --algos sac --seeds 5 64 --unroll 4"
    timeout $(( left / 2 )) $P --label update_metrics_mean
    timeout $(( left / 2 )) $P --label update_metrics_last train.update_metrics=last ;;
  noise)
    bash docs/gpu/table2.sh sac_noise algo=sac $T1 train.num_seeds=10 \
      'sweep.exploration_noise=[0,0,0,0,0,0.2,0.2,0.2,0.2,0.2]' ;;
  sac_lag)  # why SAC lags TQC (docs/RESULTS.md): 2e5 steps each at Table 1 settings (the Table 2
            # runs: SAC 25.4%, TQC 57.0% at 201,600), ~200 s each with compile on an H100 (estimate from the Table 2 rates)
    bash docs/gpu/table2.sh sac_noise6 algo=sac $T1 train.num_seeds=6 train.total_env_steps=200000 \
      'sweep.exploration_noise=[0,0,0,0.2,0.2,0.2]'
    bash docs/gpu/table2.sh sac_1critic algo=sac $T1 train.num_seeds=3 train.total_env_steps=200000 agent.n_critics=1
    bash docs/gpu/table2.sh tqc_drop12 algo=tqc $T1 train.num_seeds=3 train.total_env_steps=200000 \
      agent.top_quantiles_to_drop=12 ;;
  tasks)  # half of the call each: slide, then pick-and-place (SAC, preset=gpu_fast, 3 seeds)
    end=${DEADLINE:-$(( $(date +%s) + 560 ))}
    for task in slide pick_and_place; do
      R=.runs/${task}_fast; mkdir -p $OUT/${task}_fast
      left=$(( end - $(date +%s) )); [ $task = slide ] && left=$(( left / 2 ))
      timeout -s INT $left python3 train.py env=$task algo=sac preset=gpu_fast train.num_seeds=3 \
        train.total_env_steps=20480000 \
        tensorboard=false checkpoint.every_chunks=0 hydra.run.dir=$R resume=auto > $OUT/${task}_fast/train.log 2>&1
      cp $R/config.json $R/metrics.jsonl $R/summary.json $OUT/${task}_fast/ 2>/dev/null; tail -2 $OUT/${task}_fast/train.log
    done ;;
  *) echo "usage: $0 tqc|profile|profile_quick|noise|sac_lag|tasks"; exit 2 ;;
esac
