"""Host loop: compile once, then run chunks; between chunks only evaluate, log and save."""

from __future__ import annotations

import dataclasses
import contextlib
import json
import math
import os
import signal
import threading
import time
from typing import Any, Dict

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from agents import make_agent
from agents.checkpoint import Checkpointer
from agents.logger import RunLogger
from agents.loop import chunk_steps, make_train, prefill_steps
from agents.memory import check_fits
from agents.parallel import AXIS, combine_metrics, make_parallel_train
from agents.plot import read_metrics, reached
from agents.run_config import RunConfig, resolve_devices
from agents.sweep import apply as apply_sweep
from agents.sweep import as_dict as sweep_dict
from agents.sweep import groups as sweep_groups
from mjx_push import make_env


def seed_keys(seed: int, num_seeds: int) -> jax.Array:
    """One PRNG key per vmapped seed: fold_in(PRNGKey(seed), i)."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(num_seeds))


def build(cfg: RunConfig):
    """The compiled pieces of a run: (trainer, jitted init/prefill/chunk/evaluate); with
    ``train.eval_in_chunk`` the chunk is ``train_chunk_eval`` (it takes the evaluation keys too).

    On one device the trainer is vmapped over seeds; with ``train.num_devices != 1`` it is
    data-parallel over the devices (agents.parallel) and vmapped over seeds on each, and the
    chunk/evaluate metrics are combined over devices, so the runner sees (num_seeds,) metrics
    either way. ``trainer`` is the per-device one (its venv, spec and loop config).
    """
    env = make_env(cfg.env)
    devices = resolve_devices(cfg.train)
    if len(devices) == 1:
        trainer = make_train(cfg.train, env, make_agent(cfg.agent))
        fns = {
            "init": jax.jit(lambda keys: apply_sweep(jax.vmap(trainer.init)(keys), cfg.sweep)),
            "prefill": jax.jit(jax.vmap(trainer.prefill), donate_argnums=0),
            "chunk": jax.jit(jax.vmap(trainer.train_chunk_eval if cfg.train.eval_in_chunk else trainer.train_chunk),
                             donate_argnums=0),
            "evaluate": jax.jit(jax.vmap(trainer.evaluate)),
        }
        return trainer, fns
    pt = make_parallel_train(cfg.train, env, cfg.agent, devices)

    def chunk(ts):
        ts, m = pt.train_chunk(ts)
        return ts, combine_metrics(m)

    fns = {
        "init": jax.jit(lambda keys: _by_device(apply_sweep(pt.init(keys), cfg.sweep), pt.mesh)),
        "prefill": jax.jit(pt.prefill, donate_argnums=0),
        "chunk": jax.jit(chunk, donate_argnums=0),
        "evaluate": jax.jit(lambda a, k: combine_metrics(pt.evaluate(a, k))),
    }
    return pt.trainer, fns


def _by_device(ts, mesh):
    """Every leaf sharded over its leading (device) axis, as pt.init makes them: the swept values
    apply_sweep writes are broadcast constants, which XLA would otherwise lay out replicated."""
    spec = NamedSharding(mesh, PartitionSpec(AXIS))
    return jax.tree.map(lambda x: jax.lax.with_sharding_constraint(x, spec), ts)


def _summarise(m: Dict[str, Any]) -> Dict[str, Any]:
    out = {}
    for k, v in m.items():
        a = np.asarray(v)
        out[k] = a.tolist()
        if a.dtype.kind == "f":
            out[f"{k}_mean"] = float(a.mean())
            if k in ("eval_success", "train_success"):
                out[f"{k}_std"] = float(a.std())
    return out


class _StopRequest:
    """SIGTERM / SIGINT while training: finish the chunk running now, checkpoint it and stop
    (what a cluster's preemption or a Ctrl-C needs). A repeat within REPEAT_S seconds is taken as
    the same request (launchers often signal both a wrapper and its process group); a later one
    terminates the process at once with that signal (the earlier checkpoints are atomic)."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)
    REPEAT_S = 2.0

    def __init__(self, stream=None):
        self.signum = None
        self.t = 0.0
        self.stream = stream  # where the acknowledgement goes (the run's log stream)

    def __call__(self, signum, frame):
        if self.signum is None:
            self.signum, self.t = signum, time.monotonic()
            print(f"{self.name} received: finishing the chunk in progress, then saving a checkpoint and stopping "
                  f"(the same signal again, more than {self.REPEAT_S:g} s later, stops at once without that "
                  f"checkpoint)", file=self.stream, flush=True)
            return
        if time.monotonic() - self.t < self.REPEAT_S:
            return
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)

    @property
    def name(self):
        return None if self.signum is None else signal.Signals(self.signum).name

    @contextlib.contextmanager
    def installed(self):
        if threading.current_thread() is not threading.main_thread():  # handlers only work there
            yield self
            return
        old = {s: signal.signal(s, self) for s in self.SIGNALS}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h if h is not None else signal.SIG_DFL)  # None: set from C


def _wait_ready(tree, poll_s: float = 0.002) -> None:
    """Wait until every array in ``tree`` is computed by polling, not by one blocking call: Python
    runs signal handlers only between bytecodes, so a SIGTERM is acknowledged within ``poll_s``
    instead of after the chunk (minutes on a laptop CPU). Adds at most ``poll_s`` per chunk."""
    leaves = [x for x in jax.tree.leaves(tree) if isinstance(x, jax.Array)]
    while not all(x.is_ready() for x in leaves):
        time.sleep(poll_s)


def _by_group(success, cfg: RunConfig) -> Dict[str, Any]:
    """Final eval success of each group of seeds with the same swept values (agents.sweep)."""
    if success is None:
        return {}
    s = np.atleast_1d(np.asarray(success, float))
    return {label: {"mean": float(s[idx].mean()), "std": float(s[idx].std()), "seeds": idx}
            for label, idx in sweep_groups(cfg.sweep, cfg.train.num_seeds)}


def _mark_first(first: Dict[str, Any], success_mean: float, rec: Dict[str, Any]) -> None:
    """Record in `first` the env steps and wall-clock at which success first reached 50%, 90% and 95%."""
    for thr in (0.5, 0.9, 0.95):
        key = f"first_{int(thr * 100)}"
        if key not in first and reached(success_mean, thr):
            first[key] = {"env_steps": rec["env_steps"], "wall_s": rec["wall_s"]}


def _rounding_note(tc, steps_per_chunk: int) -> str:
    """Says so when a chunk (the steps between evaluations) is not train.eval_every long: it is a
    whole number of vector steps of num_envs envs each (and of episodes' update pattern)."""
    if steps_per_chunk == tc.eval_every:
        return ""
    return f" (train.eval_every={tc.eval_every} rounded to whole vector steps of {tc.num_envs} envs)"


def _eval_keys(eval_base, chunk: int, num_seeds: int):
    """The evaluation keys of chunk ``chunk``, one per seed."""
    return jax.vmap(lambda s: jax.random.fold_in(jax.random.fold_in(eval_base, chunk), s))(jnp.arange(num_seeds))


def _finish(cfg, rec, ev, first, log, total, t_train, steps0) -> None:
    """Adds a chunk's evaluation ``ev`` to its record ``rec``; marks, writes and reports it. Raises
    FloatingPointError (after writing it) when the evaluation is not finite."""
    rec.update(_summarise(ev))
    _mark_first(first, rec["eval_success_mean"], rec)
    if cfg.sweep:  # each group of seeds with the same swept values gets its own thresholds too
        by_group = first.setdefault("by_group", {})
        for label, g in _by_group(rec["eval_success"], cfg).items():
            _mark_first(by_group.setdefault(label, {}), g["mean"], rec)
    log.write(rec)
    log.progress(rec, total, t_train, steps0)
    bad = [k for k in ev if not np.all(np.isfinite(np.asarray(ev[k])))]
    if bad:
        raise FloatingPointError(f"non-finite evaluation metrics {bad} at chunk {rec['chunk']} (env step "
                                 f"{rec['env_steps']}); the run stops here. Lower the learning rates or set "
                                 f"agent.max_grad_norm, then resume from its last checkpoint with resume=<run dir>.")


def _train_chunks(cfg, fns, chunk, ts, ckpt, log, first, start_chunk, n_chunks, steps_per_chunk, eval_base,
                  t_start, t_train, wall_offset, stop_after_chunks, stopper, pending=None):
    """Chunks start_chunk..n_chunks-1: train, evaluate, log, check, checkpoint. Returns (last, rec).

    With ``train.eval_in_chunk`` the chunk evaluates the policy it starts from (the previous chunk's),
    so a chunk's record is written after the next chunk; ``pending`` is the record waiting for its
    evaluation (it goes into every checkpoint's metadata), and at the end or a stop it gets a
    separate evaluation, so that a stopped run's log is complete up to its checkpoint."""
    tc = cfg.train
    rec: Dict[str, Any] = {}
    last = start_chunk
    steps0 = None  # env steps before this process's first chunk, for the ETA
    for i in range(start_chunk, n_chunks):
        tc0 = time.time()
        if tc.eval_in_chunk:  # ev: of the policy after chunk i-1 (for i = 0: after prefill, not kept)
            ts, m, ev = chunk(ts, _eval_keys(eval_base, max(i - 1, 0), tc.num_seeds))
        else:
            ts, m = chunk(ts)
            ev = fns["evaluate"](ts.agent, _eval_keys(eval_base, i, tc.num_seeds))
        _wait_ready((m, ev))  # lets a signal's handler speak while the chunk runs
        m, ev = jax.device_get((m, ev))
        now = time.time()
        new = {"chunk": i + 1, **_summarise(m)}
        new["env_steps"] = int(np.asarray(m["env_steps"])[0])
        steps0 = new["env_steps"] - steps_per_chunk if steps0 is None else steps0
        new["grad_steps"] = int(np.asarray(m["grad_steps"])[0])
        new["wall_s"] = wall_offset + now - t_start
        new["env_steps_per_s"] = steps_per_chunk * tc.num_seeds / max(now - tc0, 1e-9)
        # Checked before this chunk's checkpoint is written: a diverged state is never saved.
        bad = [k for k in m if np.asarray(m[k]).dtype.kind == "f" and not np.all(np.isfinite(np.asarray(m[k])))]
        if "nonfinite_params" in m and np.any(np.asarray(m["nonfinite_params"]) > 0) and "nonfinite_params" not in bad:
            bad.append("nonfinite_params")
        if tc.eval_in_chunk and pending is not None:
            rec = pending
            _finish(cfg, rec, ev, first, log, tc.total_env_steps, t_train, steps0)
        pending = new
        last = i + 1
        stop = (stop_after_chunks is not None and last >= stop_after_chunks) or stopper.signum is not None
        if not tc.eval_in_chunk or bad or last == n_chunks or stop:  # this chunk's evaluation, now
            if tc.eval_in_chunk:
                ev = jax.device_get(fns["evaluate"](ts.agent, _eval_keys(eval_base, i, tc.num_seeds)))
            rec, pending = pending, None
            if bad:
                log.write({**rec, **_summarise(ev)})
                ckpt.mgr.wait_until_finished()  # an earlier chunk's async save completes first
                raise FloatingPointError(
                    f"non-finite training metrics or parameters {bad} at chunk {i + 1} (env step {rec['env_steps']}); "
                    f"the run stops here and this chunk is not saved; the last good checkpoint in {ckpt.dir} is kept "
                    f"(chunk {ckpt.latest()}). Lower the learning rates or set agent.max_grad_norm, then resume "
                    f"from it with resume=<run dir>."
                )
            _finish(cfg, rec, ev, first, log, tc.total_env_steps, t_train, steps0)
        if ckpt.should_save(last, last == n_chunks or stop):
            meta = {"chunk": last, "first": first, "wall_s": new["wall_s"]}
            ckpt.save(last, ts, meta if pending is None else {**meta, "pending": pending})
        if stop:
            break
    return last, rec


def run(cfg: RunConfig, run_dir: str, tensorboard: bool = True, stream=None, resume: bool = False,
        stop_after_chunks: int | None = None, wandb: dict | None = None) -> Dict[str, Any]:
    """Train ``cfg.train.num_seeds`` agents; write metrics, checkpoints, summary; return the summary.

    resume: continue from the latest checkpoint in ``run_dir`` (metrics past it are dropped).
    stop_after_chunks: stop (after saving) once this many chunks are done in total; for tests
    and for runs split across time-limited jobs.
    SIGTERM or SIGINT (Ctrl-C) during training stops the run after the chunk in progress, with a
    checkpoint of it; the summary then says ``"stopped_by": "SIGTERM"`` and ``complete: false``.
    (During init, prefill and compile a signal acts as usual: there is nothing to save yet.)
    Everything is traced under ``train.matmul_precision`` (jax.default_matmul_precision).
    """
    with matmul_precision(cfg.train.matmul_precision):
        return _run(cfg, run_dir, tensorboard, stream, resume, stop_after_chunks, wandb)


def matmul_precision(name: str):
    """Context for tracing under a float32 matmul precision; "default" leaves JAX's (TF32 on recent
    NVIDIA GPUs, full float32 on CPU)."""
    return contextlib.nullcontext() if name == "default" else jax.default_matmul_precision(name)


def compile_at_once(lowered: Dict[str, Any]) -> Dict[str, Any]:
    """``{name: lowered.compile()}``, the compiles running side by side in threads (XLA releases the
    GIL while it compiles). Daemon threads, joined with a timeout, so that Ctrl-C still ends the
    process at once; the first compile error is raised."""
    out, errors = {}, []

    def work(name, low):
        try:
            out[name] = low.compile()
        except BaseException as e:  # noqa: BLE001 - re-raised in the calling thread
            errors.append(e)

    threads = [threading.Thread(target=work, args=item, daemon=True, name=f"compile-{item[0]}")
               for item in lowered.items()]
    for t in threads:
        t.start()
    for t in threads:
        while t.is_alive():
            t.join(0.1)
    if errors:
        raise errors[0]
    return out


def _run(cfg: RunConfig, run_dir: str, tensorboard, stream, resume, stop_after_chunks, wandb) -> Dict[str, Any]:
    t_start = time.time()
    if cfg.train.num_devices == 0:  # "all local devices": store the count, which the state's layout depends on
        cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, num_devices=len(resolve_devices(cfg.train))))
    tc = cfg.train
    trainer, fns = build(cfg)
    local = trainer.cfg  # per device (the whole run's on one device)
    check_fits(dataclasses.replace(cfg, train=local), trainer.venv, trainer.spec)  # before anything is allocated
    os.makedirs(run_dir, exist_ok=True)
    cfg_path = os.path.join(run_dir, "config.json")
    if not resume or not os.path.exists(cfg_path):
        with open(cfg_path + ".tmp", "w") as f:
            json.dump(dataclasses.asdict(cfg), f, indent=2)
        os.replace(cfg_path + ".tmp", cfg_path)
    log = RunLogger(run_dir, tensorboard=tensorboard, stream=stream, wandb=wandb, config=dataclasses.asdict(cfg))
    ckpt = Checkpointer(run_dir, cfg.checkpoint)
    steps_per_chunk = chunk_steps(local) * tc.num_envs
    prefill_env = prefill_steps(local, trainer.venv.episode_length) * tc.num_envs
    n_chunks = max(1, math.ceil((tc.total_env_steps - prefill_env) / steps_per_chunk))
    eval_base = jax.random.PRNGKey(cfg.seed + 1_000_003)

    t0 = time.time()
    print(f"compiling and prefilling ({jax.devices()[0].platform}; about a minute on a laptop CPU) ...",
          file=log.stream, flush=True)
    ts = fns["init"](seed_keys(cfg.seed, tc.num_seeds))
    # prefill, chunk and evaluation traced against init's state (prefill and chunk return a state of
    # the same shapes and shardings), then compiled at once; evaluation compiled here too, so that
    # neither the first chunk's rate nor its ETA holds a compile
    keys0 = _eval_keys(eval_base, 0, tc.num_seeds)
    compiled = compile_at_once({"prefill": fns["prefill"].lower(ts),
                                "chunk": fns["chunk"].lower(*((ts, keys0) if tc.eval_in_chunk else (ts,))),
                                "evaluate": fns["evaluate"].lower(ts.agent, keys0)})
    ts = compiled["prefill"](ts)
    start_chunk, first, wall_offset, pending = 0, {}, 0.0, None
    if resume and ckpt.latest() is not None:
        ts, meta = ckpt.restore(ts)
        start_chunk, first, wall_offset = int(meta["chunk"]), dict(meta["first"]), float(meta["wall_s"])
        pending = meta.get("pending")  # eval_in_chunk: the checkpoint's chunk's record, still without its evaluation
        log.truncate(start_chunk - (pending is not None))
        print(f"resumed {run_dir} from the checkpoint after chunk {start_chunk}", file=log.stream, flush=True)
    elif resume:
        log.truncate(0)
        print(f"no checkpoint in {run_dir}: starting from scratch", file=log.stream, flush=True)
    chunk = compiled["chunk"]
    fns = {**fns, "evaluate": compiled["evaluate"]}
    jax.block_until_ready(ts)
    compile_s = time.time() - t0
    print(
        f"[{cfg.agent.algo}] {cfg.env.task}: {tc.num_seeds} seed(s) x {tc.num_envs} envs, {n_chunks} chunks of "
        f"{steps_per_chunk} env steps{_rounding_note(tc, steps_per_chunk)}; compile+prefill {compile_s:.1f}s on "
        f"{jax.devices()[0].platform}",
        file=log.stream,
        flush=True,
    )
    t_train = time.time()
    stopper = _StopRequest(log.stream)
    with stopper.installed():  # also around the wait for the last (asynchronous) checkpoint write
        try:
            last, rec = _train_chunks(cfg, fns, chunk, ts, ckpt, log, first, start_chunk, n_chunks, steps_per_chunk,
                                      eval_base, t_start, t_train, wall_offset, stop_after_chunks, stopper, pending)
        finally:
            ckpt.close()
            log.close()
    if start_chunk >= n_chunks:  # resumed a finished run: its last record is the result
        recs = read_metrics(run_dir)
        rec = recs[-1] if recs else {}
    stopped_by = stopper.name if last < n_chunks else None  # a signal during the last chunk stops nothing
    if stopped_by:
        print(f"{stopper.name}: stopped after chunk {last} of {n_chunks}; its checkpoint is in {ckpt.dir}. "
              f"Continue with: python train.py resume={run_dir}", file=log.stream, flush=True)
    summary = {
        "algo": cfg.agent.algo,
        "task": cfg.env.task,
        "num_seeds": tc.num_seeds,
        "num_envs": tc.num_envs,
        "complete": last >= n_chunks,
        "stopped_by": stopped_by,  # SIGTERM / SIGINT, or None
        "chunks": last,
        "env_steps": rec.get("env_steps"),
        "grad_steps": rec.get("grad_steps"),
        "final_eval_success": rec.get("eval_success"),
        "final_eval_success_mean": rec.get("eval_success_mean"),
        "final_eval_success_std": rec.get("eval_success_std"),
        "eval_episodes": tc.eval_episodes,
        "sweep": sweep_dict(cfg.sweep),
        "final_eval_success_by_group": _by_group(rec.get("eval_success"), cfg),
        "first_reached": first,
        "compile_s": compile_s,
        "train_s": time.time() - t_train,
        "wall_s": wall_offset + time.time() - t_start,
        "device": str(jax.devices()[0]),
        "device_kind": jax.devices()[0].device_kind,  # the card's name, e.g. "NVIDIA H100 80GB HBM3"
        "jax": jax.__version__,
    }
    with open(os.path.join(run_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    return summary
