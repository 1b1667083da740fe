#!/usr/bin/env bash
# docs/RESULTS.md's Table 2 on one GPU: `mjx-push table2` (DDPG, SAC, TQC x 5 seeds x 5e5 env steps, Table 1
# settings) started once in a process session of its own, so that it trains on across calls of at most 10 minutes
# on one warm machine; each call watches it for up to BUDGET seconds and brings back what it has so far:
#   $OUT/log.txt         the launcher's progress lines and each run's last lines
#   $OUT/table2.tgz      <algo>/{metrics.jsonl,config.json,summary.json,train.log}, table2.png, <algo>.out
# The code runs from a copy made by the first call (CODE), so later calls' working trees do not change it.
#   OUT=<dir> BUDGET=560 COMMIT=<hash> bash scripts/gpu/table2_full.sh [overrides for all three runs]
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-560}; CODE=${CODE:-/tmp/code}; T2=${T2:-/tmp/table2}
LOG=$T2.launcher.log; PIDFILE=$T2.pid
export PYTHONUNBUFFERED=1
start=$(date +%s)
mkdir -p "$OUT"
exec > >(tee -a "$OUT/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
alive() { [ -f "$PIDFILE" ] && kill -0 "$(cat "$PIDFILE")" 2>/dev/null; }
if ! alive && [ ! -f "$T2/table2.png" ]; then
  if [ ! -d "$CODE" ]; then
    mkdir -p "$CODE" && tar cf - --exclude=./.whl --exclude=./.warp --exclude=./.git --exclude=./runs . | tar xf - -C "$CODE"
    echo "${COMMIT:-unknown}" > "$CODE/COMMIT"
  fi
  (cd "$CODE" && python3 -c "import jax, mujoco, warp; print('jax', jax.__version__, 'mujoco', mujoco.__version__, \
'warp', warp.__version__, jax.devices())")
  echo "starting mjx-push table2 --out $T2 $* (code of commit $(cat "$CODE/COMMIT" 2>/dev/null))"
  (cd "$CODE" && setsid python3 -m agents table2 --out "$T2" --poll 60 "$@" >> "$LOG" 2>&1 < /dev/null &
   echo $! > "$PIDFILE")
  sleep 2
fi
seen=0
while alive && [ $(( $(date +%s) - start )) -lt "$BUDGET" ]; do
  sleep 15
  n=$(wc -l < "$LOG"); [ "$n" -gt "$seen" ] && { tail -n +"$((seen + 1))" "$LOG" | grep -v '^\[#'; seen=$n; }
done
tail -n +"$((seen + 1))" "$LOG" | grep -v '^\[#'
alive && echo "table2: still running after this call's ${BUDGET} s" || echo "table2: the launcher has ended"
for a in ddpg sac tqc; do echo "-- $a"; grep -v '^\[#' "$T2/$a/train.log" 2>/dev/null | tail -3; done
(cd "$T2" && tar czf "$OUT/table2.tgz" --exclude='*/checkpoint*' --exclude='*/tb' \
  $(ls -d */metrics.jsonl */config.json */summary.json */train.log table2.png ./*.out 2>/dev/null))
echo "call done in $(( $(date +%s) - start )) s"
