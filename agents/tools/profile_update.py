"""Gradient-step microbenchmark and kernel profile of the update loop (not a test).

    mjx-push benchmark update --algos sac tqc --seeds 5 10 --unroll 1 4 --steps 512 [--trace]
    mjx-push benchmark update --algos ddpg sac tqc --together steps --seeds 5 --unroll 4 --steps 512

For each (algo, seeds, unroll): the loop's update (``--steps`` steps in one scan, vmapped over seeds) on a
synthetic full buffer; grad steps/s summed over seeds, ms and work-launching ops per step; ``--trace`` adds GPU
kernels and kernel time per step, busy fraction and top kernels. ``params_sha`` is a digest of the agent states
after the first call: two runs (say under other XLA flags) that took the same gradient steps to the bit print
the same. XLA flags apply per process (set XLA_FLAGS and run again); the matmul precision is
``--matmul-precision``, not ``train.matmul_precision``.

``--together`` puts every algorithm of ``--algos`` (each with its own seeds, networks and buffer) in one program,
to measure what one process training them side by side would cost: ``loops``, each algorithm's update loop one
after the other in the program; ``steps``, one loop whose body takes a group of ``--unroll`` gradient steps of
every algorithm, each group's HER batches drawn at its start. "ms/step" is then a round: one gradient step of
every algorithm."""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
import os
import re
import time

import jax
import jax.numpy as jnp
import numpy as np

from agents.host.compile import matmul_precision
from agents.host.program import build_program, seed_keys
from agents.host.settings import compose_config
from agents.replay import buffer as rb
from agents.replay.her import relabel_prob
from agents.training.loop import draws_ahead, make_update
from mjx_push.tools.gpu_trace import traced

# instructions that launch no work of their own
_FREE = {
    "parameter",
    "get-tuple-element",
    "tuple",
    "constant",
    "bitcast",
    "after-all",
    "partition-id",
    "replica-id",
    "opt-barrier",
}


def synthetic_buffer(key, capacity, num_envs, T, obs_size, goal_size, action_size) -> rb.ReplayBuffer:
    """A full buffer of random episodes (every row finished, length T)."""
    buf = rb.init(capacity, num_envs, T, obs_size, goal_size, action_size)
    k1, k2, k3, k4 = jax.random.split(key, 4)
    return buf.replace(
        obs=jax.random.normal(k1, buf.obs.shape),
        ag=0.1 * jax.random.normal(k2, buf.ag.shape),
        dg=0.1 * jax.random.normal(k3, buf.dg.shape),
        action=jax.random.uniform(k4, buf.action.shape, minval=-1.0, maxval=1.0),
        length=jnp.full(buf.length.shape, T, jnp.int32),
    )


def _computations(hlo: str):
    """{name: [instruction lines]} of an HLO module's text."""
    comps, name = {}, None
    for line in hlo.splitlines():
        m = re.match(r"^(?:ENTRY )?%?([\w.\-]+) .*\{$", line)
        if m and not line.startswith(" "):
            name = m.group(1)
            comps[name] = []
        elif name is not None and line.startswith("  ") and "=" in line:
            comps[name].append(line.strip())
    return comps


def _opcode(instr: str) -> str:
    rhs = instr.split("=", 1)[1].strip()
    # "f32[512,256]{1,0} fusion(...), kind=kLoop" or "(f32[..], ..) custom-call(...)"
    m = re.search(r"(?:^|[\s)}\]])([a-z][\w\-]*)\(", rhs)
    return m.group(1) if m else "?"


def body_op_counts(hlo: str) -> collections.Counter:
    """Work-launching ops in the biggest while body of a compiled module, by kind."""
    comps = _computations(hlo)
    bodies = set()
    for lines in comps.values():
        for ins in lines:
            m = re.search(r"\bbody=%?([\w.\-]+)", ins)
            if m and _opcode(ins) == "while":
                bodies.add(m.group(1))
    if not bodies:
        return collections.Counter()
    body = max(bodies, key=lambda b: len(comps.get(b, [])))
    counts = collections.Counter()
    for ins in comps.get(body, []):
        op = _opcode(ins)
        if op in _FREE:
            continue
        if op == "fusion":
            kind = re.search(r"kind=(k\w+)", ins)
            op = f"fusion:{kind.group(1) if kind else '?'}"
        elif op == "custom-call":
            tgt = re.search(r'custom_call_target="([^"]+)"', ins)
            op = f"custom-call:{tgt.group(1) if tgt else '?'}"
        counts[op] += 1
    return counts


def params_sha(tree) -> str:
    """A short digest of every leaf's bytes (shapes and dtypes included): equal for bit-identical states."""
    h = hashlib.sha256()
    for x in jax.tree.leaves(tree):
        a = np.asarray(x)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def save_params(path: str, tree) -> None:
    """Every leaf of ``tree`` to ``path`` (.npz, in ``jax.tree.leaves`` order), for ``compare_params``."""
    np.savez(path, *[np.asarray(x) for x in jax.tree.leaves(tree)])


def compare_params(path_a: str, path_b: str) -> dict:
    """How far two ``save_params`` files are apart: the largest absolute difference over the float leaves, the
    largest relative one (|a - b| / max(|a|, 1e-6)), the leaves that differ and whether any value is not finite."""
    a, b = np.load(path_a), np.load(path_b)
    if sorted(a.files) != sorted(b.files):
        raise ValueError(f"{path_a} and {path_b} hold different trees")
    abs_d, rel_d, differ, finite = 0.0, 0.0, 0, True
    for k in a.files:
        x, y = a[k], b[k]
        if x.shape != y.shape:
            raise ValueError(f"{path_a} and {path_b} hold different trees")
        if not np.issubdtype(x.dtype, np.floating):
            differ += int(np.any(x != y))
            continue
        finite &= bool(np.all(np.isfinite(x)) and np.all(np.isfinite(y)))
        d = np.abs(x.astype(np.float64) - y.astype(np.float64))
        differ += int(np.any(d > 0))
        abs_d = max(abs_d, float(d.max(initial=0.0)))
        rel_d = max(rel_d, float((d / np.maximum(np.abs(x.astype(np.float64)), 1e-6)).max(initial=0.0)))
    return {
        "max_abs_diff": abs_d,
        "max_rel_diff": rel_d,
        "leaves_differ": differ,
        "leaves": len(a.files),
        "finite": finite,
    }


def _setup(algo: str, num_seeds: int, unroll: int, extra):
    """One algorithm's config, env, agent, initial agent states (S, ...), synthetic buffers and relabel probs."""
    cfg = compose_config([f"algo={algo}", f"train.num_seeds={num_seeds}", f"train.update_unroll={unroll}", *extra])
    program = build_program(cfg)
    tc, env, agent, spec = cfg.train, program.env, program.agent, program.trainer.spec
    keys = seed_keys(0, num_seeds)
    agents_ = jax.jit(jax.vmap(lambda k: agent.init(k, spec)))(keys)
    bufs = jax.jit(
        jax.vmap(
            lambda k: synthetic_buffer(
                k, tc.buffer_size, tc.num_envs, env.episode_length, env.observation_size, env.goal_size, env.action_size
            )
        )
    )(keys)
    relabel = jnp.full((num_seeds,), relabel_prob(tc.n_sampled_goal), jnp.float32)  # traced, as in the loop
    return tc, env, agent, agents_, bufs, keys, relabel


def _each(ups, states, bufs, keys, relabels):
    """Every algorithm's update on its own state, buffer, key and relabel prob: (states, metrics) as tuples."""
    out = [u(a, b, k, r) for u, a, b, k, r in zip(ups, states, bufs, keys, relabels)]
    return tuple(o[0] for o in out), tuple(o[1] for o in out)


def make_together(parts, steps: int, unroll: int, how: str, ahead=None, metrics="sampled"):
    """together(states, bufs, keys, relabels) -> (states, metrics): ``steps`` gradient steps of every algorithm of
    ``parts`` ((train config, env, agent) each; states, buffers, keys and relabel probs are tuples in that order,
    each vmapped over its seeds), ``how``: ``loops`` (each algorithm's ``make_update`` loop in turn) or ``steps``
    (one scan over groups of ``unroll`` steps, each group every algorithm's ``make_update`` of ``unroll`` steps)."""
    if how not in ("loops", "steps"):
        raise ValueError(f"together={how!r} is not allowed; choose one of ('loops', 'steps')")
    if how == "loops":
        ups = [jax.vmap(make_update(tc, env, agent, steps, ahead, metrics)) for tc, env, agent in parts]

        return lambda states, bufs, keys, relabels: _each(ups, states, bufs, keys, relabels)
    if steps % unroll:
        raise ValueError(f"--steps {steps} must be a multiple of --unroll {unroll} with --together steps")
    ups = [jax.vmap(make_update(tc, env, agent, unroll, True, metrics)) for tc, env, agent in parts]

    def together(states, bufs, keys, relabels):
        group_keys = [jax.vmap(lambda k: jax.random.split(k, steps // unroll), out_axes=1)(k) for k in keys]

        body = lambda states, ks: _each(ups, states, bufs, ks, relabels)
        states, m = jax.lax.scan(body, tuple(states), tuple(group_keys))
        return states, jax.tree.map(lambda v: jnp.mean(v, axis=0), m)

    return together


def _compile_and_time(f, state, rest, steps: int, reps: int, trace: bool, kernels: int = 8):
    """Compile the jitted ``f(state, *rest) -> (state, metrics)``, call it once, then time ``reps`` calls of
    ``steps`` gradient steps each: (fields of the result, the state after the first call on the host, the
    compiled HLO text, the work-launching ops of its biggest loop body); with ``trace`` also the GPU kernels."""
    t = time.perf_counter()
    compiled = f.lower(state, *rest).compile()
    compile_s = time.perf_counter() - t
    hlo = compiled.as_text()
    state, _ = compiled(state, *rest)
    first = jax.device_get(state)  # a host copy: the next call donates ``state``
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        state, m = compiled(state, *rest)
        jax.block_until_ready(m)
        best = min(best, time.perf_counter() - t)
    res = {"compile_s": round(compile_s, 1), "ms_per_step": 1e3 * best / steps}
    if trace:
        _, k, d = traced(compiled, state, *rest, top=kernels)
        res["trace_dir"] = d  # for TensorBoard's profile plugin or Perfetto
        if k is not None:
            res.update(
                {
                    "kernels_per_step": k["kernels"] / steps,
                    "kernel_us_per_step": 1e6 * k["kernel_s"] / steps,
                    "busy_fraction": k["busy_fraction"],
                    "top_kernels_ms": k["top"],
                    "top_kernels_count": k["top_counts"],
                }
            )
    return res, first, hlo, body_op_counts(hlo), best


def profile_together(
    algos, num_seeds: int, unroll: int, steps: int, reps: int, trace: bool, extra, how: str, metrics="sampled"
):
    """``--together``: every algorithm of ``algos`` in one program (``make_together``), timed as ``profile_one``."""
    setups = [_setup(a, num_seeds, unroll, extra) for a in algos]
    parts = [(tc, env, agent) for tc, env, agent, *_ in setups]
    states, bufs, keys, relabels = (tuple(s[i] for s in setups) for i in range(3, 7))
    f = jax.jit(make_together(parts, steps, unroll, how, None, metrics), donate_argnums=0)
    timed, first, _, ops, best = _compile_and_time(f, states, (bufs, keys, relabels), steps, reps, trace)
    per_iter = unroll if how == "steps" else max(1, min(unroll, steps))
    res = {
        "algo": "+".join(algos),
        "together": how,
        "num_seeds": num_seeds,
        "batch_size": setups[0][0].batch_size,
        "unroll": unroll,
        "steps": steps,
        "metrics": metrics,
        "compile_s": timed.pop("compile_s"),
        "grad_steps_per_s": len(algos) * num_seeds * steps / best,
        "ms_per_step": timed.pop("ms_per_step"),
        "ops_per_step": sum(ops.values()) / per_iter,
        "ops": {k: v / per_iter for k, v in ops.most_common()},
        "params_sha": params_sha(first),
        "params_sha_each": [params_sha(x) for x in first],
        **timed,
    }
    return res


def profile_one(
    algo: str,
    num_seeds: int,
    unroll: int,
    steps: int,
    reps: int,
    trace: bool,
    extra,
    ahead=None,
    metrics="sampled",
    kernels: int = 8,
    hlo_dir=None,
    params_dir=None,
):
    tc, env, agent, agents_, bufs, keys, relabel = _setup(algo, num_seeds, unroll, extra)
    update = make_update(tc, env, agent, steps, ahead, metrics)
    f = jax.jit(jax.vmap(update), donate_argnums=0)
    timed, first, hlo, ops, best = _compile_and_time(f, agents_, (bufs, keys, relabel), steps, reps, trace, kernels)
    if params_dir:
        os.makedirs(params_dir, exist_ok=True)
        save_params(os.path.join(params_dir, f"{algo}.npz"), first)
    per_iter = max(1, min(unroll, steps))
    res = {
        "algo": algo,
        "num_seeds": num_seeds,
        "batch_size": tc.batch_size,
        "unroll": unroll,
        "steps": steps,
        "sample": "ahead" if (draws_ahead(tc, steps) if ahead is None else ahead) else "per_step",
        "metrics": metrics,
        "compile_s": timed.pop("compile_s"),
        "grad_steps_per_s": num_seeds * steps / best,
        "ms_per_step": timed.pop("ms_per_step"),
        "ops_per_step": sum(ops.values()) / per_iter,
        "ops": {k: v / per_iter for k, v in ops.most_common()},
        "params_sha": params_sha(first),
        **timed,
    }
    if hlo_dir:
        os.makedirs(hlo_dir, exist_ok=True)
        name = f"{algo}_s{num_seeds}_u{unroll}_{'_'.join(x.replace('=', '-') for x in extra) or 'default'}"
        res["hlo"] = os.path.join(hlo_dir, re.sub(r"[^\w.\-]", "_", name) + ".hlo.txt")
        with open(res["hlo"], "w") as f:
            f.write(hlo)
    return res


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algos", nargs="+", default=["sac"])
    p.add_argument("--seeds", nargs="+", type=int, default=[5])
    p.add_argument("--unroll", nargs="+", type=int, default=[1])
    p.add_argument("--steps", type=int, default=512, help="sequential gradient steps per timed call")
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--trace", action="store_true", help="also capture a profiler trace (GPU kernel stats)")
    p.add_argument(
        "--search-method",
        default=None,
        choices=["scan", "scan_unrolled", "sort", "compare_all"],
        help="override agents.replay.buffer.SEARCH_METHOD (the replay row search)",
    )
    p.add_argument(
        "--matmul-precision",
        default="default",
        choices=["default", "bf16_f32", "tensorfloat32", "float32"],
        help="jax.default_matmul_precision while tracing (train.matmul_precision)",
    )
    p.add_argument(
        "--sample",
        default=None,
        choices=["ahead", "per_step"],
        help="the HER batches drawn ahead of the gradient steps or one by one (default: the loop's rule)",
    )
    p.add_argument(
        "--metrics",
        default="sampled",
        choices=["sampled", "all"],
        help="the loop's metrics from each unrolled group's last step (the loop's) or from every step",
    )
    p.add_argument(
        "--together",
        default=None,
        choices=["loops", "steps"],
        help="every algorithm of --algos in one program: their update loops in turn, or one loop of all their steps",
    )
    p.add_argument("--kernels", type=int, default=8, help="with --trace: the kernels kept, by total time")
    p.add_argument("--hlo-dir", default=None, help="write each compiled program's optimised HLO text here")
    p.add_argument(
        "--save-params",
        default=None,
        metavar="DIR",
        help="write each algorithm's agent states after the first call to DIR/<algo>.npz (see --compare)",
    )
    p.add_argument(
        "--compare",
        nargs=2,
        default=None,
        metavar=("DIR_A", "DIR_B"),
        help="only compare two --save-params folders, algorithm by algorithm, and print how far apart they are",
    )
    p.add_argument("--label", default="", help="free-form label stored with each result (e.g. the XLA flags)")
    p.add_argument("--json", default=None, help="append each result as one JSON line to this file")
    p.add_argument("overrides", nargs="*", help="extra Hydra-style overrides, as for mjx-push train")
    a = p.parse_intermixed_args(argv)  # overrides before, between or after the options
    if a.compare:
        for name in sorted(f for f in os.listdir(a.compare[0]) if f.endswith(".npz")):
            r = compare_params(*(os.path.join(d, name) for d in a.compare))
            print(json.dumps({"algo": name[: -len(".npz")], "a": a.compare[0], "b": a.compare[1], **r}))
        return 0
    if a.search_method:
        rb.SEARCH_METHOD = a.search_method
    print(f"# {jax.devices()[0]} jax {jax.__version__} XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r} {a.label}")
    print(
        f"# replay row search: {a.search_method or rb.SEARCH_METHOD}; matmul precision: {a.matmul_precision}; "
        f"batches drawn: {a.sample or 'the loop rule'}; metrics: {a.metrics}"
    )
    print(
        "| algo | seeds | batch | unroll | grad steps/s | ms/step | ops/step | kernels/step | kernel us/step "
        "| GPU busy | compile s | params_sha |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    groups = [a.algos] if a.together else [[algo] for algo in a.algos]
    for algos in groups:
        algo = "+".join(algos)
        for s in a.seeds:
            for u in a.unroll:
                with matmul_precision(a.matmul_precision):
                    ahead = None if a.sample is None else a.sample == "ahead"
                    if a.together:
                        r = profile_together(algos, s, u, a.steps, a.reps, a.trace, a.overrides, a.together, a.metrics)
                    else:
                        r = profile_one(
                            algo,
                            s,
                            u,
                            a.steps,
                            a.reps,
                            a.trace,
                            a.overrides,
                            ahead,
                            a.metrics,
                            a.kernels,
                            a.hlo_dir,
                            a.save_params,
                        )
                r["matmul_precision"] = a.matmul_precision
                r["label"], r["xla_flags"], r["search_method"] = (
                    a.label,
                    os.environ.get("XLA_FLAGS", ""),
                    rb.SEARCH_METHOD,
                )
                r["device_kind"], r["jax"] = jax.devices()[0].device_kind, jax.__version__
                print(
                    f"| {algo} | {s} | {r['batch_size']} | {u} | {r['grad_steps_per_s']:,.0f} | "
                    f"{r['ms_per_step']:.3f} | {r['ops_per_step']:.0f} | "
                    f"{r.get('kernels_per_step', float('nan')):.0f} | "
                    f"{r.get('kernel_us_per_step', float('nan')):.0f} | {r.get('busy_fraction', float('nan')):.2f} | "
                    f"{r['compile_s']} | {r['params_sha']} |",
                    flush=True,
                )
                if "trace_dir" in r:
                    print(f"#   trace: {r['trace_dir']}", flush=True)
                if a.json:
                    with open(a.json, "a") as f:
                        f.write(json.dumps(r) + "\n")
    return 0
