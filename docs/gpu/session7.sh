#!/usr/bin/env bash
# GPU work of session 7 (2026-12-14), issue 7: where a Table 2 process's time goes.
# Start each call with the wheel install of docs/BENCHMARKS.md and DEADLINE=$(( $(date +%s) + 585 )).
#   bash docs/gpu/session7.sh probe   # carry [".whl"]: (1) the env step at Table 2's batch (64 envs x 5
#                                     # seeds = 320) as it is, with XLA command buffers that include WHILE
#                                     # and CONDITIONAL (the solver's while loop has no known trip count: on a
#                                     # GPU each iteration is a device-to-host round trip), and with 1 and 2
#                                     # Newton iterations (bounds only: the physics would change); (2) a SAC
#                                     # Table 2 program's pieces (rollout, update, chunk, evaluation) timed
#                                     # and traced, with those command buffers too if the env gains 10%;
#                                     # then the warm part in the time left.
#   bash docs/gpu/session7.sh warm    # each Table 2 program (DDPG, SAC, TQC) compiled alone into $PWD/.xla_cache
#                                     # (ignored: kept while the machine stays warm; also $OUT/xla_cache.tgz)
#   bash docs/gpu/session7.sh table2  # the whole Table 2 through agents.table2 (MPS) from that cache; a call
#                                     # that ends first stops the runs with a checkpoint; the same command
#                                     # continues them
#   bash docs/gpu/session7.sh profile # SAC update rate at 64 / 128 / 256 seeds, TF32 vs bfloat16 matmuls
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
end=${DEADLINE:-$(( $(date +%s) + 560 ))}
CB=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE
ALGOS=${ALGOS:-ddpg sac tqc}; STEPS=${STEPS:-5952}
T2X="tensorboard=false checkpoint.every_chunks=0 checkpoint.save_buffer=false"
T2=${T2:-"train.num_envs=64 train.num_seeds=5 train.update_unroll=4 train.update_metrics=last"}  # (CPU check: T2=preset=cpu_smoke)
left() { echo $(( end - $(date +%s) )); }
case "${1:-}" in
  run_pieces)  # only what a run does per chunk, SAC, Table 2 shapes: chunk + evaluation vs the chunk with it inside
    timeout $(( $(left) - 5 )) python3 -m agents.benchmark algo=sac $T2 --chunks 3 --no-pure --json $OUT/bench.jsonl \
      | grep -E '"(chunk_s|evaluate_s|chunk_eval_s|eval_share_of_run|run_env_steps_per_s|run_env_steps_per_s_eval_in_chunk|train_env_steps_per_s|[a-z_]*compile_s|init_prefill_s|device|jax)"' ;;
  probe)
    B="python3 -m mjx_push.benchmark --batch-sizes 320 --steps 50 --repeats 3"
    ms() { awk -F'|' '/^\| 320 /{gsub(/ /,"",$6); print $6}' $1; }  # ms per control step from the table
    echo "== env step, batch 320: default"; timeout 60 $B | tee $OUT/env_default.txt
    echo "== env step, batch 320: command buffers incl. WHILE"; XLA_FLAGS=$CB timeout 60 $B | tee $OUT/env_cb.txt
    if [ -z "${QUICK:-}" ]; then  # QUICK=1: without these two bounds and without the warm part
      echo "== env step, batch 320: 2 Newton iterations (bound)"; timeout 60 $B --solver-iterations 2 | tail -1
      echo "== env step, batch 320: 1 Newton iteration (bound: no solver loop)"; timeout 60 $B --solver-iterations 1 | tail -1
    fi
    gain=$(python3 -c "print(int(100 * (1 - float('$(ms $OUT/env_cb.txt)') / float('$(ms $OUT/env_default.txt)'))))" 2>/dev/null || echo 0)
    echo "command buffers: env step ${gain}% faster"
    J=$OUT/bench.jsonl; variants=(""); [ "$gain" -ge 10 ] && variants+=("$CB")  # the whole program only if the env gains
    for algo in ${BENCH_ALGOS:-sac}; do
      for flags in "${variants[@]}"; do
        [ $(left) -lt 150 ] && { echo "agents.benchmark $algo XLA_FLAGS=$flags: too little time left, skipped"; continue; }
        echo "== $algo Table 2 program pieces, XLA_FLAGS='$flags'"
        XLA_FLAGS=$flags timeout $(( $(left) - 10 )) python3 -m agents.benchmark algo=$algo $T2 --chunks 2 --trace \
          --json $J > $OUT/bench_${algo}_$([ -n "$flags" ] && echo cb || echo default).log 2>&1; echo "rc=$?"
      done
    done
    python3 - $J <<'PY'
import json, sys
for line in open(sys.argv[1]):
    r = json.loads(line)
    print(f"-- {r['algo']} XLA_FLAGS={r.get('xla_flags', '')[:40]!r}")
    for k in ("rollout", "update", "evaluate", "chunk", "chunk_eval"):
        print(f"  {k:9s} {1e3 * r[k + '_s']:9.1f} ms  compile {r[k + '_compile_s']:5.1f} s  kernels {r.get(k + '_kernels', '-')}"
              f"  kernel ms {r.get(k + '_kernel_ms', float('nan')):8.1f}  busy {r.get(k + '_gpu_busy', float('nan')):.2f}")
        print("     top", r.get(k + "_top_kernels_ms", [])[:4])
    print(f"  eval share of run {r['eval_share_of_run']:.3f}  run env steps/s {r['run_env_steps_per_s']:,.0f}  "
          f"train env steps/s {r['train_env_steps_per_s']:,.0f}  with eval_in_chunk {r['run_env_steps_per_s_eval_in_chunk']:,.0f}")
PY
    [ -z "${QUICK:-}" ] && bash $0 warm ;;
  warm)  # the Table 2 programs compiled alone into $PWD/.xla_cache (kept on a warm machine; also $OUT/xla_cache.tgz)
    C=$PWD/.xla_cache
    for algo in $ALGOS; do
      [ $(left) -lt 75 ] && { echo "warm $algo: too little time left, skipped"; continue; }
      rm -rf /tmp/warm_$algo
      timeout $(( $(left) - 10 )) python3 train.py algo=$algo $T2 $T2X train.total_env_steps=$STEPS compile_cache=$C \
        hydra.run.dir=/tmp/warm_$algo > /tmp/warm_$algo.log 2>&1; rc=$?
      echo "| warm | $algo | $(grep -o 'compile+prefill [0-9.]*s' /tmp/warm_$algo.log) | rc=$rc |"
    done
    du -sh $C; tar czf $OUT/xla_cache.tgz -C $PWD .xla_cache; ls -la $OUT/xla_cache.tgz ;;
  table2)  # the whole Table 2 through agents.table2 (three processes under MPS), from $PWD/.xla_cache
    C=$PWD/.xla_cache; [ -d $C ] && echo "cache: $(du -sh $C | cut -f1)" || echo "cache: none (cold compile)"
    # checkpoint only at the end (or at a stop: with its buffer, so that a continuation is exact)
    timeout -s INT $(( $(left) - 20 )) python3 -m agents.table2 --out .runs/t2 --algos $ALGOS --poll 60 $T2 \
      tensorboard=false checkpoint.every_chunks=0 \
      compile_cache=$C > $OUT/table2.log 2>&1; echo "agents.table2 rc=$?"
    grep -E "^table2:|^\|" $OUT/table2.log
    for algo in $ALGOS; do
      R=.runs/t2/$algo; mkdir -p $OUT/t2_$algo; cp $R/metrics.jsonl $R/summary.json $OUT/t2_$algo/ 2>/dev/null
      grep -o 'compile+prefill [0-9.]*s' $R/train.log; tail -1 $R/train.log
    done ;;
  profile)  # the 100k grad steps/s target: SAC update rate, float32 (TF32) vs bfloat16 matmuls, 64-256 seeds
    P="python3 -m agents.profile_update train.update_metrics=last train.buffer_size=100000 --steps 256 --reps 2 --json $OUT/profile.jsonl --algos sac --unroll 4"
    for seeds in ${SEEDS:-64 128 256}; do
      for prec in default bfloat16; do
        [ $(left) -lt 60 ] && { echo "profile $seeds $prec: too little time left, skipped"; continue; }
        timeout $(( $(left) - 5 )) $P --seeds $seeds --matmul-precision $prec --label ${prec}_$seeds
      done
    done ;;
  *) echo "usage: $0 probe|run_pieces|warm|table2|profile"; exit 2 ;;
esac
