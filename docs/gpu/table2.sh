#!/usr/bin/env bash
# One Table 2 run on the GPU: bash docs/gpu/table2.sh NAME [overrides...]
# Table 1 settings, 64 envs x 5 seeds; run dir $RUNS/NAME (default .runs, git-ignored; session 3
# found it gone at the next call on a warm machine, so session 4 tries RUNS=/tmp/runs); resumes
# from its last checkpoint if it exists; stops at $DEADLINE (epoch seconds) and copies the metrics
# to $OUT/NAME/.
set -u
name=$1; shift
OUT=${OUT:-/tmp/out}; RUNS=${RUNS:-.runs}; R=$RUNS/$name; mkdir -p $RUNS $OUT/$name
left=$(( ${DEADLINE:-$(( $(date +%s) + 560 ))} - $(date +%s) ))
res=""; [ -f $R/config.json ] && res="resume=$R"
echo "== $name: ${left}s left ${res}"
if [ $left -gt 60 ]; then
  PYTHONUNBUFFERED=1 timeout -s INT $left python3 train.py train.num_envs=64 train.num_seeds=5 "$@" \
    tensorboard=false checkpoint.every_chunks=16 checkpoint.keep=1 checkpoint.save_buffer=true \
    hydra.run.dir=$R $res > $OUT/$name/train.log 2>&1
  echo "$name rc=$?"
fi
cp $R/config.json $R/metrics.jsonl $OUT/$name/ 2>/dev/null; cp $R/summary.json $OUT/$name/ 2>/dev/null
grep -v -i "warp\|absl" $OUT/$name/train.log | grep -E "compile|resumed|rror" | head -5
tail -2 $OUT/$name/train.log
