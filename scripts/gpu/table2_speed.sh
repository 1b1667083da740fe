#!/usr/bin/env bash
# docs/BENCHMARKS.md's Table 2 speed figures on one GPU, in parts chosen by PARTS (any of: update train table2
# gpu_fast main sample flags); each part gets what is left of BUDGET seconds, and a part run again on the same machine runs
# again:
#   update    mjx-push benchmark update: DDPG, SAC, TQC x agent.update sequential | fused (5 seeds, Table 1, unroll 4),
#             fused with train.matmul_precision=bf16_f32, and a kernel trace of SAC in each order (JAX only: no Warp)
#   train     mjx-push benchmark train at Table 2's shape (SAC, 5 seeds x 64 envs): the chunk without evaluation, with
#             the evaluation after it and with it overlapping (agent.update=fused; sequential too where SEQ is set);
#             whether overlap's training is bit-identical
#   table2    DDPG, SAC and TQC at Table 2's shape as three processes under CUDA MPS for T2_SECONDS: env steps/s each
#   gpu_fast  python train.py algo=sac preset=gpu_fast train.stop_at_success=0.95: time to 95 %
#   main      python train.py algo=sac train.stop_at_success=0.95 (Table 1, one seed) at 64 and at 16 envs, each for at
#             most MAIN_SECONDS: env steps/s, time to 95 %
#   sample    mjx-push benchmark update at a Table 2 vector step's 64 gradient steps (5 seeds, unroll 4), the HER
#             batches drawn ahead in one call or one by one (--sample), DDPG, SAC, TQC, and a kernel trace of SAC
#             each way where TRACE is set (MJX-JAX model: no Warp needed)
#   flags     mjx-push benchmark update (5 seeds, Table 1, unroll 4, agent.update=fused): DDPG, SAC, TQC with the loop's
#             metrics from every gradient step and from each unrolled group's last (--metrics), then SAC under each
#             XLA_FLAGS of FLAGS (a ';'-separated list) and a kernel trace of SAC (JAX only: no Warp)
#   kernels   mjx-push benchmark update (5 seeds, Table 1, unroll 4, agent.update=fused): every kernel of a SAC, TQC and
#             DDPG step (and SAC's sequential step) with its time, the compiled HLO of each (gzipped under $OUT/hlo);
#             SAC at batch 256 and 1,024 and at 15 seeds; SAC under XLA_FLAGS=--xla_gpu_autotune_level=0; SAC compiled
#             twice with a persistent compilation cache (JAX only: no Warp)
#   flagsweep mjx-push benchmark update (5 seeds, Table 1, unroll 4, agent.update=fused) under each XLA_FLAGS of SWEEP
#             (a ';'-separated list; "none" is the default flags) for each algorithm of SWEEP_ALGOS (default sac); every
#             result also goes to $RUNS/flagsweep.jsonl, which later calls on the same warm machine add to, and the
#             fastest flag that beats the default by 3 % on every algorithm measured is written to $RUNS/best_xla_flags
#             (SAC's alone: $RUNS/best_xla_flags_sac)
#   gpu_fast3 python train.py algo=sac preset=gpu_fast three times: on a machine whose Warp kernels and compilation
#             cache are cold (to 95 %), with Warp's kernels built but compile_cache=null (compile and prefill only), and
#             with both caches warm (to 95 %); GF_RUNS="cold warm" picks among cold, nocache and warm
#   gpu_fast_variants  python train.py algo=sac preset=gpu_fast train.stop_at_success=0.95 <variant> for each variant
#             of GF_VARIANTS (a ';'-separated list of override strings), each to its stop or GF_SECONDS
#   concurrent mjx-push benchmark update (5 seeds, Table 1, unroll 4, agent.update=fused, --steps C_STEPS, default 512)
#             under each XLA_FLAGS of CSWEEP (a ';'-separated list; "none" is the default flags): DDPG, SAC and TQC
#             each alone, then the three together in one program (--together steps; also --together loops where
#             CLOOPS is set); a table of ms per step, the three alone summed against together, and whether each
#             algorithm's params_sha is the default flags' (the same gradient steps to the bit); rows go to
#             $RUNS/concurrent.jsonl too, which later calls on the same warm machine add to
#   floor     mjx-push benchmark update (5 seeds, Table 1 networks, unroll 4, agent.update=fused): DDPG, SAC and TQC at
#             each batch of FLOOR_BATCHES (default 32 128 512) under XLA's default command-buffer scheduling and under
#             CONCURRENT, each with a kernel trace, then bf16_f32 matmuls at batch 512 under CONCURRENT: what a gradient
#             step costs when its GEMMs have almost no arithmetic (the latency of its chain of kernels), and the
#             fastest Table 1 step measured (JAX only: no Warp)
#   mainjob   python train.py algo=sac as a user runs it (Table 1 defaults, one seed, to 5e5 env steps), stopped with
#             SIGINT after MAIN_SECONDS where it has not ended: first 90 / 95 %, env steps/s, wall-clock
# Tables go to stdout and $OUT/log.txt, raw lines to $OUT/*.jsonl, small artefacts to $OUT/artifacts.tgz.
# Needs the project's wheels installed, gymnasium (1.2.2) and farama-notifications among them. Warp's
# kernels build in the first Warp program of a fresh machine (80-140 s): the train part's cap allows for it.
#   OUT=<dir> BUDGET=540 PARTS="train table2" EXTRA="agent.update=fused" bash scripts/gpu/table2_speed.sh
set -u
OUT=${OUT:-/tmp/out}; BUDGET=${BUDGET:-540}; RUNS=${RUNS:-/tmp/runs}; ART=${ART:-/tmp/artifacts}
PARTS=${PARTS:-update}; EXTRA=${EXTRA:-}; T2_SECONDS=${T2_SECONDS:-200}; MAIN_SECONDS=${MAIN_SECONDS:-300}
EVALS=${EVALS:-after overlap}
export PYTHONUNBUFFERED=1
start=$(date +%s)
left() { echo $(( BUDGET - ($(date +%s) - start) )); }
cap() { local l; l=$(left); echo $(( l < $1 ? l : $1 )); }
mkdir -p "$OUT" "$RUNS" "$ART"
exec > >(tee -a "$OUT/log.txt") 2>&1
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader
python3 -c "import jax, mujoco; print('jax', jax.__version__, 'mujoco', mujoco.__version__, jax.devices())"
python3 -c "import warp; print('warp', warp.__version__)" 2>/dev/null || echo "warp: not installed"
git log -1 --format='commit %h' 2>/dev/null || true
T2="algo=sac train.num_envs=64 train.num_seeds=5 train.update_unroll=4"
summ() {  # one line from a run directory: compile, rate, first 90 / 95 %, end
  python3 - "$1" "$2" <<'PY'
import json, statistics, sys
d, label = sys.argv[1], sys.argv[2]
try:
    s = json.load(open(f"{d}/summary.json"))
    recs = [json.loads(l) for l in open(f"{d}/metrics.jsonl")]
except (OSError, ValueError) as e:
    print(f"| {label} | no summary ({e}) |"); sys.exit()
rate = statistics.median(r["env_steps_per_s"] for r in recs[3:]) if len(recs) > 4 else float("nan")
f = s.get("first_reached", {})
cell = lambda k: f"{f[k]['env_steps']:,} env steps, {f[k]['wall_s']:.1f} s" if k in f else "not reached"
print(f"| {label} | {s['compile_s']:.1f} s | {rate:,.0f} | {cell('first_90')} | {cell('first_95')} | "
      f"{s['env_steps']:,} env steps, {s['wall_s']:.1f} s, stopped_by {s['stopped_by']} | {s.get('device_kind')} |")
PY
}
for part in $PARTS; do
  [ "$(left)" -lt 40 ] && { echo "skipped $part: $(left) s left"; continue; }
  echo "== $part ($(left) s left)"
  case $part in
  update)
    U="python3 -m agents benchmark update --seeds 5 --unroll 4 --steps 512 --json $OUT/update.jsonl"
    for order in sequential fused; do
      timeout "$(cap 150)" $U --algos sac tqc ddpg --label "$order" agent.update=$order
    done
    timeout "$(cap 90)" $U --algos sac tqc --matmul-precision bf16_f32 --label fused_bf16 agent.update=fused
    for order in sequential fused; do
      timeout "$(cap 60)" $U --algos sac --trace --label "${order}_trace" agent.update=$order
    done ;;
  train)
    B="python3 -m agents benchmark train $T2"; O="--chunks 3 --no-pure --json $OUT/train.jsonl"
    timeout "$(cap 420)" $B agent.update=fused $O --evaluations $EVALS 2>&1 | grep -E '^#|chunk_|eval_share|ident|compile'
    [ -n "${SEQ:-}" ] && timeout "$(cap 200)" $B agent.update=sequential $O --evaluations after 2>&1 | grep -E '^#|chunk_|eval_share' ;;
  table2)
    T2_EXTRA="tensorboard=false $EXTRA" OUT=$OUT/t2${T2_TAG:-} timeout "$(cap $((T2_SECONDS + 60)))" \
      bash scripts/gpu/table2_mps_rates.sh "$(cap "$T2_SECONDS")" mps ;;
  gpu_fast)
    rm -rf "$RUNS/gpu_fast"
    timeout -s INT -k 30 "$(cap 150)" python3 train.py algo=sac preset=gpu_fast train.stop_at_success=0.95 \
      hydra.run.dir="$RUNS/gpu_fast" $EXTRA 2>&1 | grep -v "^\[#"
    mkdir -p "$ART/gpu_fast_sac"; cp "$RUNS/gpu_fast"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/gpu_fast_sac/" ;;
  main)
    for n in ${MAIN_ENVS:-64 16}; do
      rm -rf "$RUNS/main_$n"
      timeout -s INT -k 30 "$(cap "$MAIN_SECONDS")" python3 train.py algo=sac train.num_envs=$n \
        train.stop_at_success=0.95 hydra.run.dir="$RUNS/main_$n" $EXTRA 2>&1 | grep -v "^\[#" | tail -6
      mkdir -p "$ART/main_$n"; cp "$RUNS/main_$n"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/main_$n/" 2>/dev/null
    done ;;
  sample)
    U="python3 -m agents benchmark update --seeds 5 --unroll 4 --steps 64 --reps 30 --json $OUT/sample.jsonl"
    for s in per_step ahead; do
      timeout "$(cap 200)" $U --algos sac tqc ddpg --sample $s --label "sample_$s" env.backend=mjx
    done
    [ -n "${TRACE:-}" ] && for s in per_step ahead; do
      timeout "$(cap 60)" $U --algos sac --sample $s --trace --label "sample_${s}_trace" env.backend=mjx
    done ;;
  flags)
    U="python3 -m agents benchmark update --seeds 5 --unroll 4 --steps 512 --json $OUT/flags.jsonl agent.update=fused"
    for m in all sampled; do
      timeout "$(cap 120)" $U --algos sac tqc ddpg --metrics $m --label "metrics_$m"
    done
    IFS=';' read -r -a flags <<< "${FLAGS:---xla_gpu_enable_triton_gemm=false;--xla_gpu_triton_gemm_any=true;--xla_gpu_enable_cublaslt=true}"
    for f in "${flags[@]}"; do
      XLA_FLAGS="$f" timeout "$(cap 60)" $U --algos sac --label "flags $f" || echo "XLA_FLAGS=$f: failed"
    done
    timeout "$(cap 60)" $U --algos sac --trace --label sampled_trace ;;
  flagsweep)
    U="python3 -m agents benchmark update --seeds 5 --unroll 4 --steps 512 --json $OUT/flagsweep.jsonl env.backend=mjx"
    IFS=';' read -r -a flags <<< "${SWEEP:-none}"
    for f in "${flags[@]}"; do
      [ "$f" = none ] && f=""
      XLA_FLAGS="$f" timeout "$(cap 90)" $U --algos ${SWEEP_ALGOS:-sac} --label "flags=$f" agent.update=fused $EXTRA \
        || echo "XLA_FLAGS=$f: failed"
    done
    cat "$OUT/flagsweep.jsonl" >> "$RUNS/flagsweep.jsonl" 2>/dev/null
    python3 - "$RUNS/flagsweep.jsonl" "$RUNS/best_xla_flags" <<'PY'
import collections, json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if '"flags=' in l]
best = collections.defaultdict(dict)  # flags -> algo -> fastest ms/step
for r in rows:
    f, a = r["label"][len("flags="):], r["algo"]
    best[f][a] = min(best[f].get(a, 1e9), r["ms_per_step"])
base = best.get("", {})
print("| XLA_FLAGS | " + " | ".join(f"{a} ms/step (vs default)" for a in sorted(base)) + " |")
win = None
for f, by in sorted(best.items(), key=lambda kv: kv[1].get("sac", 1e9)):
    cells = [f"{by[a]:.3f} ({by[a] / base[a] - 1:+.1%})" if a in by else "" for a in sorted(base)]
    print(f"| {f or '(default)'} | " + " | ".join(cells) + " |")
    if f and base and all(a in by and by[a] < 0.97 * base[a] for a in base) and win is None:
        win = f
open(sys.argv[2], "w").write(win or "")
sac = sorted((by["sac"], f) for f, by in best.items() if f and "sac" in by and by["sac"] < 0.97 * base.get("sac", 0))
open(sys.argv[2] + "_sac", "w").write(sac[0][1] if sac else "")
print("fastest flags beating the default by 3 % on every algorithm:", win or "none")
PY
    ;;
  floor)
    U="python3 -m agents benchmark update --seeds 5 --unroll 4 --steps 512 --trace --json $OUT/floor.jsonl"
    U="$U env.backend=mjx agent.update=fused $EXTRA"
    C=--xla_gpu_command_buffer_scheduling_mode=CONCURRENT
    for f in "" "$C"; do
      for b in ${FLOOR_BATCHES:-32 128 512}; do
        XLA_FLAGS="$f" timeout "$(cap 150)" $U --algos ddpg sac tqc --label "flags=$f" train.batch_size=$b \
          2>&1 | grep -E '^\| (ddpg|sac|tqc) ' || echo "XLA_FLAGS=$f batch $b: failed"
      done
    done
    XLA_FLAGS="$C" timeout "$(cap 150)" $U --algos ddpg sac tqc --matmul-precision bf16_f32 --label "flags=$C" \
      2>&1 | grep -E '^\| (ddpg|sac|tqc) ' || echo "bf16_f32: failed"
    python3 - "$OUT/floor.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print("| XLA_FLAGS | matmul precision | batch | algo | ms / step | ops / step | GPU kernels / step | kernel us / step | GPU busy |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for r in rows:
    f = lambda k, fmt: format(r[k], fmt) if isinstance(r.get(k), (int, float)) else ""
    print(f"| {r['xla_flags'] or '(default)'} | {r['matmul_precision']} | {r['batch_size']} | {r['algo']} | "
          f"{f('ms_per_step', '.3f')} | {f('ops_per_step', '.1f')} | {f('kernels_per_step', '.1f')} | "
          f"{f('kernel_us_per_step', '.0f')} | {f('busy_fraction', '.0%')} |")
PY
    ;;
  concurrent)
    U="python3 -m agents benchmark update --seeds 5 --unroll 4 --steps ${C_STEPS:-512} --json $OUT/concurrent.jsonl"
    U="$U env.backend=mjx agent.update=fused $EXTRA"
    IFS=';' read -r -a flags <<< "${CSWEEP:-none;--xla_gpu_command_buffer_scheduling_mode=CONCURRENT}"
    for f in "${flags[@]}"; do
      [ "$f" = none ] && f=""
      XLA_FLAGS="$f" timeout "$(cap 150)" $U --algos ddpg sac tqc --label "flags=$f" || echo "XLA_FLAGS=$f alone: failed"
      for how in steps ${CLOOPS:+loops}; do
        XLA_FLAGS="$f" timeout "$(cap 150)" $U --algos ddpg sac tqc --together $how --label "flags=$f" \
          || echo "XLA_FLAGS=$f together $how: failed"
      done
    done
    cat "$OUT/concurrent.jsonl" >> "$RUNS/concurrent.jsonl" 2>/dev/null
    python3 - "$RUNS/concurrent.jsonl" <<'PY'
import collections, json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
by = collections.defaultdict(dict)  # (flags, steps) -> what -> row (the fastest of repeats)
for r in rows:
    what = r["algo"] if "together" not in r else f"together {r['together']}"
    key = (r["label"][len("flags="):], r["steps"])
    if what not in by[key] or r["ms_per_step"] < by[key][what]["ms_per_step"]:
        by[key][what] = r
print("| XLA_FLAGS | steps | DDPG | SAC | TQC | the three alone, summed | together steps | together loops | each algorithm's steps as with the default flags |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for (f, n), w in sorted(by.items(), key=lambda kv: (kv[0][1], kv[0][0] != "", kv[0][0])):
    ms = lambda k: f"{w[k]['ms_per_step']:.3f}" if k in w else ""
    alone = sum(w[a]["ms_per_step"] for a in ("ddpg", "sac", "tqc")) if all(a in w for a in ("ddpg", "sac", "tqc")) else None
    base = by.get(("", n), {})
    same = []
    for k in ("ddpg", "sac", "tqc", "together steps", "together loops"):
        if k in w and k in base:
            same.append(f"{k}: {'yes' if w[k]['params_sha'] == base[k]['params_sha'] else 'NO'}")
    print(f"| {f or '(default)'} | {n} | {ms('ddpg')} | {ms('sac')} | {ms('tqc')} | "
          f"{'' if alone is None else f'{alone:.3f}'} | {ms('together steps')} | {ms('together loops')} | {'; '.join(same)} |")
PY
    ;;
  gpu_fast3)
    G="python3 train.py algo=sac preset=gpu_fast train.stop_at_success=0.95"
    for run in ${GF_RUNS:-cold nocache warm}; do
      rm -rf "$RUNS/gpu_fast_$run"; x=""; t=180; [ $run = cold ] && t=${GF_COLD_SECONDS:-180}
      [ $run = nocache ] && { x="compile_cache=null train.total_env_steps=102400"; t=120; }
      timeout -s INT -k 30 "$(cap $t)" $G $x hydra.run.dir="$RUNS/gpu_fast_$run" $EXTRA 2>&1 | grep -v "^\[#" | tail -3
      summ "$RUNS/gpu_fast_$run" "gpu_fast $run"
      mkdir -p "$ART/gpu_fast_$run"
      cp "$RUNS/gpu_fast_$run"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/gpu_fast_$run/" 2>/dev/null
    done ;;
  gpu_fast_variants)
    IFS=';' read -r -a variants <<< "${GF_VARIANTS:-train.num_envs=2048}"
    i=0
    for v in "${variants[@]}"; do
      i=$((i + 1)); [ "$(left)" -lt 60 ] && { echo "skipped variant $v: $(left) s left"; continue; }
      rm -rf "$RUNS/gf_variant_$i"
      timeout -s INT -k 30 "$(cap "${GF_SECONDS:-120}")" python3 train.py algo=sac preset=gpu_fast \
        train.stop_at_success=0.95 $v hydra.run.dir="$RUNS/gf_variant_$i" $EXTRA 2>&1 | grep -v "^\[#" | tail -2
      summ "$RUNS/gf_variant_$i" "gpu_fast $v"
      mkdir -p "$ART/gf_variant_$i"
      cp "$RUNS/gf_variant_$i"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/gf_variant_$i/" 2>/dev/null
    done ;;
  mainjob)
    rm -rf "$RUNS/mainjob"
    timeout -s INT -k 30 "$(cap "$MAIN_SECONDS")" python3 train.py algo=sac hydra.run.dir="$RUNS/mainjob" $EXTRA \
      2>&1 | grep -v "^\[#" | tail -4
    summ "$RUNS/mainjob" "python train.py algo=sac"
    mkdir -p "$ART/mainjob"; cp "$RUNS/mainjob"/{metrics.jsonl,config.json,summary.json,train.log} "$ART/mainjob/" 2>/dev/null ;;
  kernels)
    U="python3 -m agents benchmark update --unroll 4 --steps 512 --json $OUT/kernels.jsonl env.backend=mjx"
    K="--trace --kernels 400 --hlo-dir $OUT/hlo"
    timeout "$(cap 200)" $U --seeds 5 --algos sac tqc ddpg $K --label kernels_fused agent.update=fused
    timeout "$(cap 70)" $U --seeds 5 --algos sac $K --label kernels_sequential agent.update=sequential
    for b in 256 1024; do
      timeout "$(cap 60)" $U --seeds 5 --algos sac --label "batch_$b" agent.update=fused train.batch_size=$b
    done
    timeout "$(cap 60)" $U --seeds 15 --algos sac --label seeds_15 agent.update=fused
    XLA_FLAGS=--xla_gpu_autotune_level=0 timeout "$(cap 60)" $U --seeds 5 --algos sac --label autotune_0 agent.update=fused
    for i in 1 2; do
      JAX_COMPILATION_CACHE_DIR=$RUNS/jax_cache timeout "$(cap 60)" $U --seeds 5 --algos sac --label "cache_$i" \
        agent.update=fused
    done
    gzip -f "$OUT"/hlo/*.txt 2>/dev/null ;;
  esac
done
tar czf "$OUT/artifacts.tgz" -C "$ART" . 2>/dev/null
echo "done in $(( $(date +%s) - start )) s"
