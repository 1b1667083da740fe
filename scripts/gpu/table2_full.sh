#!/usr/bin/env bash
# docs/RESULTS.md's Table 2 on one GPU: `mjx-push table2` (DDPG, SAC, TQC x 5 seeds x 5e5 env steps, Table 1
# settings) started once, each process in a session of its own, so that the runs train on across calls of at
# most 10 minutes on one warm machine (the device may end the launcher when a call returns; its runs go on);
# each call watches them for up to BUDGET seconds and brings back what there is so far:
#   $OUT/log.txt         progress lines
#   $OUT/table2.tgz      <algo>/{metrics.jsonl,config.json,summary.json,train.log}, <algo>.out, table2.png
# The code runs from a copy made by the first call (CODE), so later calls' working trees do not change it.
#   OUT=<dir> BUDGET=560 COMMIT=<hash> bash scripts/gpu/table2_full.sh [overrides for all three runs]
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-560}; CODE=${CODE:-/tmp/code}; T2=${T2:-/tmp/table2}
LOG=$T2.launcher.log
export PYTHONUNBUFFERED=1
start=$(date +%s)
mkdir -p "$OUT"
exec > >(tee -a "$OUT/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
training() { pgrep -f "agents (table2|train) .*$T2" > /dev/null; }
done_all() { for a in ddpg sac tqc; do grep -q '"complete": true' "$T2/$a/summary.json" 2>/dev/null || return 1; done; }
if ! training && ! done_all; then
  if [ ! -d "$CODE" ]; then
    mkdir -p "$CODE" && tar cf - --exclude=./.whl --exclude=./.warp --exclude=./.git --exclude=./runs . | tar xf - -C "$CODE"
    echo "${COMMIT:-unknown}" > "$CODE/COMMIT"
  fi
  (cd "$CODE" && python3 -c "import jax, mujoco, warp; print('jax', jax.__version__, 'mujoco', mujoco.__version__, \
'warp', warp.__version__, jax.devices())")
  echo "starting mjx-push table2 --out $T2 $* (code of commit $(cat "$CODE/COMMIT"))"  # resumes runs it finds
  (cd "$CODE" && setsid python3 -m agents table2 --out "$T2" --poll 60 "$@" >> "$LOG" 2>&1 < /dev/null &)
  sleep 5
fi
while training && [ $(( $(date +%s) - start )) -lt "$BUDGET" ]; do sleep 30; for a in ddpg sac tqc; do
  echo "  $a $(tail -c 300 "$T2/$a.out" 2>/dev/null | tr '\r' '\n' | grep -v '^$' | tail -1 | cut -c1-160)"; done; done
if done_all && [ ! -f "$T2/table2.png" ]; then
  (cd "$CODE" && python3 -m agents plot "$T2/ddpg" "$T2/sac" "$T2/tqc" --out "$T2/table2.png")
fi
training && echo "table2: still training after this call's ${BUDGET} s" || echo "table2: no run is training"
for a in ddpg sac tqc; do echo "-- $a"; grep -v '^\[[#-]' "$T2/$a/train.log" 2>/dev/null | tail -2; done
(cd "$T2" && tar czf "$OUT/table2.tgz" $(ls -d */metrics.jsonl */config.json */summary.json */train.log ./*.out \
  table2.png 2>/dev/null))
echo "call done in $(( $(date +%s) - start )) s"
