"""Training-throughput benchmark (not a test).

    mjx-push benchmark train algo=sac env=push train.num_envs=64 --chunks 3 [--evaluations after overlap]

For one config (``mjx-push train`` overrides): compile times, env steps/s of pure rollouts (policy + env), grad
steps/s of pure updates (HER + update), one evaluation on its own, and the training chunk without evaluation
(``chunk_none``) and with each of ``--evaluations`` (``chunk_after``, ``chunk_overlap``: train.evaluation), whose
extra time over ``chunk_none`` is that evaluation's share of a run; ``--trace`` adds each piece's GPU kernels, kernel
time and busy fraction."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from agents.host.compile import compiler_options
from agents.host.program import build_program, local_train, merges_lanes, seed_keys
from agents.host.settings import compose_config
from agents.training.evaluation import MODES, policy_input
from agents.training.loop import chunk_steps, make_train, make_update, updates_per_step
from mjx_push.tools.gpu_trace import traced


def _time(f, *args, reps):
    out = f(*args)
    jax.block_until_ready(out)
    t = time.perf_counter()
    for _ in range(reps):
        out = f(*args)
    jax.block_until_ready(out)
    return (time.perf_counter() - t) / reps, out


def _time_chunks(f, ts, *args, reps):
    """(s per call, last output) of a chunk function donating its state: a warm-up, ``reps`` calls chained."""
    out = f(ts, *args)
    jax.block_until_ready(out)
    t = time.perf_counter()
    for _ in range(reps):
        out = f(out[0], *args)
    jax.block_until_ready(out)
    return (time.perf_counter() - t) / reps, out


def _rel_diff(a: dict, b: dict) -> float:
    """The largest relative difference between two metric dicts' float entries (0.0: equal to the bit)."""
    d = 0.0
    for k in a:
        x, y = np.asarray(a[k], np.float64), np.asarray(b[k], np.float64)
        scale = np.maximum(np.abs(x), np.abs(y))
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where(x == y, 0.0, np.abs(x - y) / np.where(scale > 0, scale, 1.0))
        d = max(d, float(np.nanmax(r, initial=0.0)))
    return d


def _put_stats(res, name, k):
    if k is not None:  # None on a CPU: the trace has no GPU kernels
        res[f"{name}_kernels"] = k["kernels"]
        res[f"{name}_kernel_ms"] = 1e3 * k["kernel_s"]
        res[f"{name}_gpu_busy"] = k["busy_fraction"]
        res[f"{name}_top_kernels_ms"] = k["top"]


def _trace_into(res, name, trace, f, *args):
    """With ``trace``: one more call of ``f`` under the profiler; its GPU kernel stats go to ``res``."""
    if trace:
        _put_stats(res, name, traced(f, *args)[1])


def _compile(res, name, fn, *args, program: str = "train_chunk", donate: bool = False):
    """``jax.jit(jax.vmap(fn))`` compiled with the run's ``program``'s options; the seconds go to res."""
    t = time.perf_counter()
    options = compiler_options(jax.devices()[0].platform, program)
    f = jax.jit(jax.vmap(fn), donate_argnums=0 if donate else (), compiler_options=options).lower(*args).compile()
    res[f"{name}_compile_s"] = time.perf_counter() - t
    _note(f"{name}: compiled in {res[f'{name}_compile_s']:.1f} s")
    return f


def _note(msg: str) -> None:
    """A progress line on stderr (what a timed-out benchmark had measured is not lost)."""
    print(f"# {msg}", file=sys.stderr, flush=True)


def bench(cfg, chunks: int, trace: bool = False, pure: bool = True, evaluations=MODES):
    """Times of each piece of one device's program for ``cfg`` (train.num_devices=1); the chunk with each of
    ``evaluations`` (train.evaluation modes) and without evaluation."""
    tc = cfg.train
    program = build_program(cfg)
    env, agent, trainer = program.env, program.agent, program.trainer
    S, N = tc.num_seeds, tc.num_envs
    n_chunk, n_upd = chunk_steps(tc), updates_per_step(tc)
    res = {
        "algo": cfg.agent.algo,
        "task": cfg.env.task,
        "num_seeds": S,
        "num_envs": N,
        "batch_size": tc.batch_size,
        "updates_per_vector_step": n_upd,
        "chunk_vector_steps": n_chunk,
    }

    t = time.perf_counter()
    ts = program.prefill(program.init(seed_keys(0, S)))
    jax.block_until_ready(ts)
    res["init_prefill_s"] = time.perf_counter() - t

    def rollout(ts):
        def body(ts, _):
            key, k = jax.random.split(ts.key)
            a = agent.act(ts.agent, policy_input(ts.env.obs), k, False)
            nxt = trainer.venv.step(ts.env, a)
            return ts.replace(env=nxt, key=key), None

        return jax.lax.scan(body, ts, None, length=n_chunk)[0]

    update = make_update(tc, env, agent, n_chunk * n_upd)

    def updates(ts):
        return update(ts.agent, ts.buffer, ts.key, ts.relabel_prob)[0]

    for name, fn in (("rollout", rollout), ("update", updates)) if pure else ():
        f = _compile(res, name, fn, ts)
        dt, _ = _time(f, ts, reps=chunks)
        res[f"{name}_s"] = dt
        _note(f"{name}: {dt:.4f} s per call")
        if name == "rollout":
            res["rollout_env_steps_per_s"] = S * N * n_chunk / dt
        else:
            res["update_grad_steps_per_s"] = S * n_chunk * n_upd / dt
        _trace_into(res, name, trace, f, ts)

    keys = seed_keys(1, S)
    f = _compile(res, "evaluate", trainer.evaluate, ts.agent, keys, program="evaluate")
    dt, _ = _time(f, ts.agent, keys, reps=chunks)
    res["evaluate_s"] = dt
    res["evaluate_env_steps_per_s"] = S * tc.eval_episodes * env.episode_length / dt
    _trace_into(res, "evaluate", trace, f, ts.agent, keys)

    chunk = jnp.zeros((S,), jnp.int32)  # the chunk index, the same for every seed
    merge = merges_lanes(jax.devices()[0].platform)  # as build_program steps the lanes

    def start(tr):  # a state of this trainer's layout (overlap's carries the lanes), prefilled
        return jax.jit(jax.vmap(tr.prefill))(jax.jit(jax.vmap(tr.init))(seed_keys(0, S)))

    last = {}  # each mode's training metrics after the same chunks from the same state
    for mode in ("none", *evaluations):
        tr = make_train(local_train(cfg), env, agent, mode, merge)
        st = start(tr)
        name = f"chunk_{mode}"
        f = _compile(res, name, tr.train_chunk, st, keys, chunk, donate=True)
        if mode == "none":
            none_run = (f, tr)  # run again below, from a fresh state
        dt, (st, m, _) = _time_chunks(f, st, keys, chunk, reps=chunks)
        last[mode] = jax.device_get(m)
        res[f"{name}_s"] = dt
        res[f"{name}_env_steps_per_s"] = S * N * n_chunk / dt
        _note(f"{name}: {dt:.4f} s per chunk, {res[f'{name}_env_steps_per_s']:,.0f} env steps/s")
        if mode != "none":
            res[f"eval_share_{mode}"] = max(0.0, 1.0 - res["chunk_none_s"] / dt)
        if trace:
            _, k, _ = traced(f, st, keys, chunk)
            _put_stats(res, name, k)
    res["train_grad_steps_per_s"] = S * n_chunk * n_upd / res["chunk_none_s"]
    if {"after", "overlap"} <= set(last):  # the same training, to the bit, whichever way it evaluates
        a, o = last["after"], last["overlap"]
        res["overlap_training_identical"] = all(np.array_equal(a[k], o[k]) for k in a)
    # how far each mode's training metrics are from none's, beside how far none's are from a second run of none
    # (an engine whose sums run in no fixed order, as on a GPU, does not repeat itself to the bit)
    res["training_rel_diff_vs_none"] = {mode: _rel_diff(last["none"], m) for mode, m in last.items() if mode != "none"}
    f, tr = none_run
    res["training_rel_diff_none_again"] = _rel_diff(
        last["none"], jax.device_get(_time_chunks(f, start(tr), keys, chunk, reps=chunks)[1][1])
    )
    _note(
        f"training rel. diff vs none: {res['training_rel_diff_vs_none']}; none again: "
        f"{res['training_rel_diff_none_again']:.3g}"
    )

    res["device"] = str(jax.devices()[0])
    res["jax"] = jax.__version__
    res["compiler_options"] = {
        p: compiler_options(jax.devices()[0].platform, p) for p in ("init", "prefill", "train_chunk", "evaluate")
    }
    return res


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("overrides", nargs="*", help="Hydra-style overrides, as for mjx-push train")
    p.add_argument("--chunks", type=int, default=3, help="timed repetitions")
    p.add_argument("--json", default=None, help="append the result as one JSON line to this file")
    p.add_argument(
        "--trace",
        action="store_true",
        help="also profile one call of each piece: GPU kernels, kernel time and busy fraction (GPU only)",
    )
    p.add_argument(
        "--no-pure",
        action="store_true",
        help="leave out the pure rollout and pure update pieces (time only what a run does per chunk)",
    )
    p.add_argument(
        "--evaluations",
        nargs="*",
        default=list(MODES),
        choices=MODES,
        help="train.evaluation modes whose chunk is timed beside the chunk without evaluation",
    )
    a = p.parse_intermixed_args(argv)  # overrides before, between or after the options
    res = bench(compose_config(a.overrides), a.chunks, a.trace, not a.no_pure, a.evaluations)
    import mujoco

    res["mujoco"] = mujoco.__version__
    res["xla_flags"] = os.environ.get("XLA_FLAGS", "")
    print(json.dumps(res, indent=1))
    if a.json:
        with open(a.json, "a") as f:
            f.write(json.dumps({"overrides": a.overrides, **res}) + "\n")
