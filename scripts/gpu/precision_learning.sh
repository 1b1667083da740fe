#!/usr/bin/env bash
# docs/RESULTS.md "bfloat16 matmul inputs against learning": each algorithm of PL_ALGOS (default "ddpg sac") at Table
# 2's shape (Table 1 settings, 5 vmapped seeds x 64 envs, train.update_unroll=4) under each train.matmul_precision of
# PL_PRECISIONS (default "default bf16_f32"), all the programs started at once under CUDA MPS and stopped with SIGINT
# after SECONDS:
#
#   OUT=<dir> [PL_EXTRA=<overrides>] bash scripts/gpu/precision_learning.sh SECONDS
#
# The same seeds (0-4) in every program, so each algorithm's two curves differ only by the matmul precision. Prints
# per program its env steps per seed, env steps/s (median per chunk from the fourth on, summed over the seeds), the
# eval success (mean and standard deviation over the seeds) at every 20k env steps per seed, and the first env steps
# at which the mean reached 50 % and 90 %. Raw metrics: $OUT/<algo>_<precision>.jsonl; rows: $OUT/precision.jsonl.
set -u
secs=${1:?seconds}
OUT=${OUT:-/tmp/out}; RUNS=${RUNS:-/tmp/runs}; D=$RUNS/precision
mkdir -p "$OUT"; rm -rf "$D"; mkdir -p "$D"
export PYTHONUNBUFFERED=1
source "$(dirname "$0")/mps.sh"
mps_start
algos=(${PL_ALGOS:-ddpg sac}); precs=(${PL_PRECISIONS:-default bf16_f32})
n=$(( ${#algos[@]} * ${#precs[@]} ))
export XLA_PYTHON_CLIENT_MEM_FRACTION=$(python3 -c "print(round(0.9 / $n, 3))")
echo "-- $n programs under MPS for $secs s, memory fraction $XLA_PYTHON_CLIENT_MEM_FRACTION, extra: ${PL_EXTRA:-none}"
pids=()
for algo in "${algos[@]}"; do
  for p in "${precs[@]}"; do
    timeout -s INT -k 40 "$secs" python3 train.py algo=$algo train.num_envs=64 train.num_seeds=5 train.update_unroll=4 \
      train.matmul_precision=$p tensorboard=false checkpoint.every_chunks=0 checkpoint.save_buffer=false \
      ${PL_EXTRA:-} hydra.run.dir="$D/${algo}_$p" > "$D/${algo}_$p.log" 2>&1 &
    pids+=($!)
  done
done
wait "${pids[@]}"
mps_stop
for f in "$D"/*/; do cp "$f/metrics.jsonl" "$OUT/$(basename "$f").jsonl" 2>/dev/null; done
python3 - "$D" "$OUT/precision.jsonl" "${PL_EXTRA:-}" <<'PY'
import glob, json, os, statistics, sys
from agents.host.rundir.metrics import read_metrics, reached
d, out, extra = sys.argv[1], sys.argv[2], sys.argv[3]
points = range(20_000, 1_000_001, 20_000)
rows = []
for m in sorted(glob.glob(f"{d}/*/metrics.jsonl")):
    name = os.path.basename(os.path.dirname(m))
    recs = read_metrics(os.path.dirname(m))
    evals = [r for r in recs if "eval_success" in r]
    if len(recs) < 5 or not evals:
        print(f"{name}: {len(recs)} chunks, too few; its log's tail:")
        os.system(f"tail -3 {d}/{name}.log")
        continue

    def at(step):  # the last evaluation at or below step env steps per seed (its policy's chunk)
        before = [r for r in evals if r["env_steps"] <= step]
        return before[-1] if before else None

    curve = {}
    for p in points:
        r = at(p)
        if r is None or p > evals[-1]["env_steps"]:
            break
        s = r["eval_success"]
        curve[p] = (statistics.mean(s), statistics.pstdev(s))
    first = {}
    for q in (0.5, 0.9):
        hit = next((r for r in evals if reached(statistics.mean(r["eval_success"]), q)), None)
        first[q] = hit["env_steps"] if hit else None
    row = {"run": name, "extra": extra, "chunks": len(recs), "env_steps": recs[-1]["env_steps"],
           "env_steps_per_s": statistics.median(r["env_steps_per_s"] for r in recs[3:]),
           "first_50": first[0.5], "first_90": first[0.9], "curve": {str(k): v for k, v in curve.items()},
           "final_eval_success": evals[-1]["eval_success"]}
    rows.append(row)
    with open(out, "a") as f:
        f.write(json.dumps(row) + "\n")
cols = sorted({p for r in rows for p in map(int, r["curve"])})
head = ["run", "env steps per seed", "env steps/s (5 seeds)", "first mean 50 %", "first mean 90 %"]
print("| " + " | ".join(head + [f"{p // 1000}k" for p in cols]) + " |")
print("| --- " * (len(head) + len(cols)) + "|")
for r in rows:
    cells = [f"{r['curve'][str(p)][0]:.0%} ± {r['curve'][str(p)][1]:.0%}" if str(p) in r["curve"] else "" for p in cols]
    fmt = lambda x: f"{x:,}" if x else "not reached"
    first = [r["run"], f"{r['env_steps']:,}", f"{r['env_steps_per_s']:,.0f}", fmt(r["first_50"]), fmt(r["first_90"])]
    print("| " + " | ".join(first + cells) + " |")
PY
