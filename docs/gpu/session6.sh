#!/usr/bin/env bash
# GPU work planned in session 6 (2026-12-14) for the next session (issue 7: Table 2 in under 10 min).
# Start each call with the wheel install of docs/BENCHMARKS.md and DEADLINE=$(( $(date +%s) + 585 )).
#   bash docs/gpu/session6.sh warm    # carry [".whl"]: the compile cache on the GPU. Each Table 2 program
#                                     # (DDPG, SAC, TQC; 64 envs x 5 seeds) compiled cold, alone, then again
#                                     # from the cache; the cache comes back as $OUT/xla_cache.tgz (untar it
#                                     # into .xla_cache/, git-ignored, for the next call; the compile
#                                     # key does not depend on train.total_env_steps: checked on the CPU)
#   bash docs/gpu/session6.sh table2  # carry [".whl", ".xla_cache"] (untar xla_cache.tgz there first): the
#                                     # whole Table 2 through `python -m agents.table2` (three processes under
#                                     # MPS) from that cache, to the end; it prints the whole wall-clock
#   bash docs/gpu/session6.sh profile # carry [".whl"]: SAC update rate with bfloat16 matmuls (update_metrics=last),
#                                     # 5 and 64 seeds (~5 min)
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
          hydra.run.dir=/tmp/warm_${pass}_$algo > /tmp/warm_${pass}_$algo.log 2>&1; rc=$?
        echo "| $pass | $algo | $(grep -o 'compile+prefill [0-9.]*s' /tmp/warm_${pass}_$algo.log) | rc=$rc |"
      done
    done
    du -sh $C; ls $C | sed 's/-[0-9a-f]*-cache$//' | sort | uniq -c
    tar czf $OUT/xla_cache.tgz -C $(dirname $C) $(basename $C); ls -la $OUT/xla_cache.tgz ;;  # one file: $OUT returns
                                                                   # at most 8, 16 MiB each
  table2)  # through the product's own launcher, agents.table2 (MPS, progress, Ctrl-C -> checkpoints)
    C=$PWD/.xla_cache; [ -d $C ] && echo "cache: $(du -sh $C | cut -f1) carried" || echo "cache: none carried (cold compile)"
    left=$(( end - $(date +%s) - 20 ))
    timeout -s INT $left python3 -m agents.table2 --out .runs/t2 --algos $ALGOS --poll 60 $T2 compile_cache=$C \
      > $OUT/table2.log 2>&1; echo "agents.table2 rc=$?"
    grep -E "^table2:|^\|" $OUT/table2.log
    for algo in $ALGOS; do
      R=.runs/t2/$algo; mkdir -p $OUT/t2_$algo; cp $R/metrics.jsonl $R/summary.json $OUT/t2_$algo/ 2>/dev/null  # 7 files in all
      grep -o 'compile+prefill [0-9.]*s' $R/train.log; tail -1 $R/train.log
    done ;;
  profile)  # issue 7's unmeasured learner levers: bfloat16 matmuls, with update_metrics=last, at 5 and 64 seeds
    P="python3 -m agents.profile_update train.update_metrics=last --steps 512 --json $OUT/profile.jsonl --algos sac --unroll 4"
    for seeds in 5 64; do
      timeout 90 $P --seeds $seeds --label last_f32_$seeds
      timeout 90 $P --seeds $seeds --matmul-precision bfloat16 --label last_bf16_$seeds
    done ;;
  *) echo "usage: $0 warm|table2|profile"; exit 2 ;;
esac
