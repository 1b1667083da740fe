#!/usr/bin/env bash
# docs/BENCHMARKS.md "What the three programs' time under MPS is made of": DDPG, SAC and TQC at Table 2's shape
# (Table 1 settings, train.update_unroll=4, PROCS_ENVS envs a seed, default 64) with each algorithm's 5 seeds split
# over several processes, all of them started at once under CUDA MPS and stopped with SIGINT after SECONDS:
#
#   OUT=<dir> bash scripts/gpu/table2_procs.sh SECONDS LAYOUT [LAYOUT ...]
#
# A LAYOUT is the seeds of each of an algorithm's processes, comma-separated: "5" is mjx-push table2's three
# processes, "3,2" six, "1,1,1,1,1" fifteen. Each process gets XLA_PYTHON_CLIENT_MEM_FRACTION=0.9/processes.
# Prints, per layout, each algorithm's env steps/s (its processes' median per chunk from the fourth chunk on, summed)
# and the whole table's: that sum, and the env steps all processes made in the window where every one of them was
# past its third chunk. PROCS_EXTRA: overrides for every process; PROCS_TAG: a suffix for the layout's folders. Raw
# metrics go to $OUT/<envs>x<layout><tag>/<algo>_<i>.jsonl, rows to $OUT/procs.jsonl.
set -u
secs=${1:?seconds per layout}; shift
OUT=${OUT:-/tmp/out}; RUNS=${RUNS:-/tmp/runs}; ENVS=${PROCS_ENVS:-64}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
source "$(dirname "$0")/mps.sh"
mps_start
for layout in "$@"; do
  IFS=',' read -r -a split <<< "$layout"
  n=$(( 3 * ${#split[@]} ))
  export XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(round(0.9 / $n, 3))")
  tag="${ENVS}x${layout//,/-}${PROCS_TAG:-}"; D=$RUNS/procs_$tag; rm -rf "$D"; mkdir -p "$D" "$OUT/$tag"
  echo "-- layout $layout: $n processes, $ENVS envs a seed, mem fraction $XLA_PYTHON_CLIENT_MEM_FRACTION, ${secs} s"
  pids=()
  for algo in ddpg sac tqc; do
    i=0
    for s in "${split[@]}"; do
      timeout -s INT -k 40 "$secs" python3 train.py algo=$algo train.num_envs=$ENVS train.num_seeds=$s \
        train.update_unroll=4 seed=$((1000 * i)) tensorboard=false checkpoint.every_chunks=0 \
        checkpoint.save_buffer=false ${PROCS_EXTRA:-} hydra.run.dir="$D/${algo}_$i" > "$D/${algo}_$i.log" 2>&1 &
      pids+=($!); i=$((i + 1))
    done
  done
  wait "${pids[@]}"
  for f in "$D"/*_[0-9]; do cp "$f/metrics.jsonl" "$OUT/$tag/$(basename "$f").jsonl" 2>/dev/null; done
  python3 - "$D" "$layout" "$ENVS" "$OUT/procs.jsonl" "${PROCS_EXTRA:-}" <<'PY'
import glob, json, os, statistics, sys
from agents.host.rundir.metrics import read_metrics
d, layout, envs, out, extra = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4], sys.argv[5]
runs = {}
for m in sorted(glob.glob(f"{d}/*_[0-9]/metrics.jsonl")):
    runs[os.path.basename(os.path.dirname(m))] = read_metrics(os.path.dirname(m))
by_algo, starts, ends, first = {}, [], [], []
for name, recs in runs.items():
    algo = name.split("_")[0]
    rate = statistics.median(r["env_steps_per_s"] for r in recs[3:]) if len(recs) > 4 else float("nan")
    by_algo[algo] = by_algo.get(algo, 0.0) + rate
    if len(recs) > 4:
        starts.append(recs[2]["wall_s"]); ends.append(recs[-1]["wall_s"]); first.append(recs[0]["wall_s"])
    else:
        print(f"{name}: {len(recs)} chunks, too few; its log's tail:")
        os.system(f"tail -3 {d}/{name}.log")


def env_steps_at(recs, t):
    """A run's env steps (all its seeds; a record's env_steps is per seed) at wall-clock t, linearly between chunks."""
    seeds = len(recs[-1]["buffer_size"])
    for a, b in zip(recs, recs[1:]):
        if a["wall_s"] <= t <= b["wall_s"]:
            return seeds * (a["env_steps"] + (b["env_steps"] - a["env_steps"]) * (t - a["wall_s"]) / (b["wall_s"] - a["wall_s"]))


# env steps all runs made in [t0, t1], every run past its third chunk
window = float("nan")
if starts and len(starts) == len(runs):
    t0, t1 = max(starts), min(ends)
    if t1 > t0:
        window = sum(env_steps_at(r, t1) - env_steps_at(r, t0) for r in runs.values()) / (t1 - t0)
chunks = {k: len(v) for k, v in runs.items()}
row = {"layout": layout, "envs": envs, "extra": extra, "processes": len(runs), "by_algo": by_algo,
       "sum_median": sum(by_algo.values()), "sum_window": window, "first_chunk_s": max(first) if first else None,
       "chunks": chunks}
open(out, "a").write(json.dumps(row) + "\n")
cells = " | ".join(f"{by_algo.get(a, float('nan')):,.0f}" for a in ("ddpg", "sac", "tqc"))
print(f"| {layout} {extra} | {len(runs)} | {envs} | {cells} | {row['sum_median']:,.0f} | {window:,.0f} | "
      f"{row['first_chunk_s'] or float('nan'):.0f} s | {min(chunks.values(), default=0)}-{max(chunks.values(), default=0)} |")
PY
done
mps_stop
true
