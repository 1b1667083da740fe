#!/usr/bin/env bash
# Next GPU session (planned 2026-12-14, not run yet). One part per 10-minute device call:
#   bash docs/gpu/session3.sh tqc     # matmul precision profile (~90 s), then TQC's full Table 2 run (~7 min)
#   bash docs/gpu/session3.sh noise   # SAC at Table 1 with / without the report's N(0, 0.2^2) action noise, 5 + 5 seeds
#   bash docs/gpu/session3.sh tasks   # SAC preset=gpu_fast on FrankaSlide (issue 9)
# Start each call with the wheel install of docs/BENCHMARKS.md (carry .whl) and DEADLINE=$(( $(date +%s) + 585 )).
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
T1="train.update_unroll=4"
case "${1:-}" in
  tqc)
    P="python3 -m agents.profile_update --steps 512 --json $OUT/profile.jsonl --algos sac"
    timeout 60 $P --seeds 5 --unroll 4 --label tf32_default
    timeout 60 $P --seeds 5 --unroll 4 --matmul-precision bfloat16 --label bf16
    bash docs/gpu/table2.sh table2_tqc algo=tqc $T1 ;;
  noise)
    bash docs/gpu/table2.sh sac_noise algo=sac $T1 train.num_seeds=10 \
      'sweep.exploration_noise=[0,0,0,0,0,0.2,0.2,0.2,0.2,0.2]' ;;
  tasks)
    R=.runs/slide_fast; mkdir -p $OUT/slide_fast
    timeout $(( ${DEADLINE:-$(( $(date +%s) + 560 ))} - $(date +%s) )) python3 train.py env=slide algo=sac preset=gpu_fast \
      train.num_seeds=3 tensorboard=false hydra.run.dir=$R > $OUT/slide_fast/train.log 2>&1
    cp $R/config.json $R/metrics.jsonl $R/summary.json $OUT/slide_fast/ 2>/dev/null; tail -3 $OUT/slide_fast/train.log ;;
  *) echo "usage: $0 tqc|noise|tasks"; exit 2 ;;
esac
