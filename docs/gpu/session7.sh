#!/usr/bin/env bash
# GPU work of session 7 (2026-12-14), issue 7: where a Table 2 process's time goes.
# Start each call with the wheel install of docs/BENCHMARKS.md and DEADLINE=$(( $(date +%s) + 585 )).
#   bash docs/gpu/session7.sh probe   # carry [".whl"]: (1) the env step at Table 2's batch (64 envs x 5
#                                     # seeds = 320) as it is, with XLA command buffers that include WHILE
#                                     # and CONDITIONAL (the solver's while loop has no known trip count: on a
#                                     # GPU each iteration is a device-to-host round trip), and with 1 and 2
#                                     # Newton iterations (bounds only: the physics would change); (2) a SAC
#                                     # Table 2 program's pieces (rollout, update, chunk, evaluation) timed
#                                     # and traced, with and without those command buffers.
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
end=${DEADLINE:-$(( $(date +%s) + 560 ))}
CB=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE
T2=${T2:-"train.num_envs=64 train.num_seeds=5 train.update_unroll=4 train.update_metrics=last"}  # (CPU check: T2=preset=cpu_smoke)
left() { echo $(( end - $(date +%s) )); }
case "${1:-}" in
  probe)
    B="python3 -m mjx_push.benchmark --batch-sizes 320 --steps 50 --repeats 3"
    echo "== env step, batch 320: default"; timeout 60 $B
    echo "== env step, batch 320: command buffers incl. WHILE"; XLA_FLAGS=$CB timeout 60 $B
    echo "== env step, batch 320: 2 Newton iterations (bound)"; timeout 60 $B --solver-iterations 2
    echo "== env step, batch 320: 1 Newton iteration (bound: no solver loop)"; timeout 60 $B --solver-iterations 1
    J=$OUT/bench.jsonl
    for flags in "" "$CB"; do
      [ $(left) -lt 150 ] && { echo "agents.benchmark XLA_FLAGS=$flags: too little time left, skipped"; continue; }
      echo "== SAC Table 2 program pieces, XLA_FLAGS='$flags'"
      XLA_FLAGS=$flags timeout $(( $(left) - 10 )) python3 -m agents.benchmark algo=sac $T2 --chunks 2 --trace --json $J \
        > $OUT/bench_$([ -n "$flags" ] && echo cb || echo default).log 2>&1; echo "rc=$?"
    done
    python3 - $J <<'PY'
import json, sys
for line in open(sys.argv[1]):
    r = json.loads(line)
    print(f"-- {r.get('xla_flags', '')[:40]!r}")
    for k in ("rollout", "update", "evaluate", "chunk"):
        print(f"  {k:9s} {1e3 * r[k + '_s']:9.1f} ms  compile {r[k + '_compile_s']:5.1f} s  kernels {r.get(k + '_kernels', '-')}"
              f"  kernel ms {r.get(k + '_kernel_ms', float('nan')):8.1f}  busy {r.get(k + '_gpu_busy', float('nan')):.2f}")
        print("     top", r.get(k + "_top_kernels_ms", [])[:4])
    print(f"  eval share of run {r['eval_share_of_run']:.3f}  run env steps/s {r['run_env_steps_per_s']:,.0f}  "
          f"train env steps/s {r['train_env_steps_per_s']:,.0f}")
PY
    ;;
  *) echo "usage: $0 probe"; exit 2 ;;
esac
