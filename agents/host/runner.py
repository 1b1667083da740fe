"""The host loop, ``summary = run(cfg, run_dir)``: compile once, then train chunk after chunk, and between chunks
only evaluate, record, check and save."""

from __future__ import annotations

import dataclasses
import json
import os
import time
from typing import Any, Callable, Dict, Optional

import jax
import numpy as np

from agents.config import Config, run_dict
from agents.host.compile import Compiles, matmul_precision
from agents.host.memory import check_fits
from agents.host.program import Program, build_program, local_train
from agents.host.report import (
    chunk_record,
    closing_lines,
    engine_name,
    mark_reached,
    nonfinite,
    nonfinite_seeds,
    opening_line,
    pending_from_json,
    pending_to_json,
    summary,
)
from agents.host.rundir.checkpoint import Checkpointer, last_complete
from agents.host.rundir.config import holds_run, record_extension, write_run_config
from agents.host.rundir.files import RunWriteError, write_file
from agents.host.rundir.metrics import RunLogger, reached, read_metrics
from agents.host.signals import CompileInterrupts, StopRequest, wait_ready
from mjx_push.physics import start_kernel_build


@dataclasses.dataclass(frozen=True)
class _Loop:
    """What the chunk loop reads (``program`` compiled); to ``first`` (when success first reached each level),
    ``confirmation`` (the last stop check's evaluation), ``pending`` (chunk -> its training metrics, rate and
    wall-clock, while its evaluation is in flight) and ``last`` (the newest record and the streak above
    stop_at_success) it adds."""

    program: Program
    ckpt: Checkpointer
    log: RunLogger
    first: Dict[str, Any]
    wall_s: Callable[[], float]  # the run's wall-clock so far, a resumed run's earlier time included
    confirmation: Dict[str, Any] = dataclasses.field(default_factory=dict)
    pending: Dict[int, Dict[str, Any]] = dataclasses.field(default_factory=dict)
    last: Dict[str, Any] = dataclasses.field(default_factory=lambda: {"rec": {}, "streak": 0})


def run(
    cfg: Config, run_dir: str, resume: bool = False, stream=None, stop_after_chunks: Optional[int] = None, devices=None
) -> Dict[str, Any]:
    """The run's summary (``resume``: from its newest intact checkpoint; ``devices``: ``resolve_devices(cfg)`` where
    the caller has them). SIGTERM, SIGINT or ``stop_after_chunks`` stop it after a chunk with a checkpoint; an
    unwritable file with RunWriteError naming the last checkpoint."""
    try:
        return _run(cfg, run_dir, resume, stream, stop_after_chunks, devices)
    except RunWriteError as e:
        step = last_complete(os.path.join(run_dir, "checkpoints"))
        kept = (
            f"no checkpoint was written, and resume={run_dir} starts the run again"
            if step is None
            else f"its last complete checkpoint, after chunk {step} "
            f"({os.path.join(run_dir, 'checkpoints', str(step))}), is kept, and resume={run_dir} continues from it"
        )
        raise RunWriteError(
            e.path, e.reason, f"the run stops here; {kept} once the directory can be written again"
        ) from None


def _run(cfg: Config, run_dir: str, resume: bool, stream, stop_after_chunks: Optional[int], devices) -> Dict[str, Any]:
    with matmul_precision(cfg.train.matmul_precision):
        program = build_program(cfg, devices=devices)
        cfg = program.cfg  # resolved: train.num_devices and train.evaluation as they are here
        check_fits(dataclasses.replace(cfg, train=local_train(cfg)), program.trainer.venv, program.trainer.spec)
        os.makedirs(run_dir, exist_ok=True)
        extends = resume and holds_run(run_dir)  # its larger total is stored once compiled and restored
        if not extends:
            write_run_config(cfg, run_dir)
        log = RunLogger(
            run_dir,
            tensorboard=cfg.tensorboard,
            stream=stream,
            wandb=dataclasses.asdict(cfg.wandb),
            config=run_dict(cfg),
        )
        ckpt = Checkpointer(run_dir, cfg.checkpoint)
        t0 = time.time()
        with CompileInterrupts() as interrupt:
            log.say(f"compiling and prefilling ({jax.devices()[0].platform}; about a minute on a laptop CPU) ...")
            program, ts, meta = _start(program, ckpt, resume, log.say, interrupt.raise_if_hit)
        if extends:
            record_extension(cfg, run_dir)
        start, offset = (int(meta["chunk"]), float(meta["wall_s"])) if meta else (0, 0.0)
        pending = pending_from_json(meta.get("pending", {})) if meta else {}
        if meta or resume:
            # records written after the checkpoint go: those of its pending chunks (0-based) and of later chunks
            log.truncate(min(pending) if pending else start)
            log.say(
                f"resumed {run_dir} from the checkpoint after chunk {start}"
                if meta
                else f"no checkpoint in {run_dir}: starting from scratch"
            )
        compile_s = time.time() - t0
        loop = _Loop(
            program,
            ckpt,
            log,
            dict(meta["first"]) if meta else {},
            lambda: offset + time.time() - t0,
            pending=pending,
        )
        with StopRequest(log.stream).installed() as stop:  # also over the wait for the last checkpoint write
            try:
                log.say(opening_line(cfg, program.n_chunks(), program.chunk_env_steps(), compile_s))
                last, learned, train_s = _train(loop, ts, start, stop_after_chunks, stop)
            except BaseException:
                ckpt.close(quiet=True)  # the error that ends the run is the one told
                log.close(quiet=True)
                raise
            try:
                ckpt.close()  # the last checkpoint's write ends here: a failed one is told
            finally:
                log.close(quiet=ckpt.failed)
    n = program.n_chunks()
    rec = loop.last["rec"]
    if start >= n:  # a finished run, resumed
        rec = (read_metrics(run_dir) or [{}])[-1]
    stopped_by = (stop.name or ("stop_at_success" if learned else None)) if last < n else None
    times = {"compile_s": compile_s, "train_s": train_s, "wall_s": loop.wall_s()}
    out = summary(cfg, rec, last, last >= n, stopped_by, loop.first, times)
    out["stop_confirmation"] = loop.confirmation or None  # the last stop check (train.stop_confirm_episodes)
    write_file(os.path.join(run_dir, "summary.json"), json.dumps(out, indent=2))
    for line in closing_lines(out, cfg, run_dir, ckpt.dir, n):
        log.say(line)
    return out


def _start(program: Program, ckpt: Checkpointer, resume: bool, say, poll):
    """(the program compiled, first state, its checkpoint's host record or None); a whole-state checkpoint is read
    while the programs compile, so a damaged one is found at once."""
    kernels = start_kernel_build(getattr(program.env, "backend", ""), getattr(program.env, "engine_model", None))
    compiles = Compiles(program)
    saved = resume and ckpt.latest() is not None
    whole = saved and program.cfg.checkpoint.save_buffer
    restored = ckpt.restore(compiles.shapes, warn=say) if whole else None
    compiled = compiles.wait(poll)
    if kernels is not None:
        kernels.wait(poll)
        note = kernels.note()
        if note:
            say(note)
    if restored is None:
        ts = compiled.prefill(compiled.init(compiled.seed_keys()))
        if saved:  # the saved agent into a freshly prefilled state
            restored = ckpt.restore(ts, warn=say)
    ts, meta = restored or (ts, None)
    jax.block_until_ready(ts)
    return compiled, ts, meta


def _confirmed(loop: _Loop, ts, i: int, env_steps: int) -> bool:
    """Whether an evaluation of train.stop_confirm_episodes other episodes of the policy after chunk ``i`` holds
    stop_at_success too (True where the chunk's own evaluation has at least as many); the line it prints says what
    it found."""
    tc = loop.program.cfg.train
    if tc.stop_confirm_episodes <= tc.eval_episodes and loop.program.eval_lag() == 0:
        return True
    episodes = max(tc.stop_confirm_episodes, tc.eval_episodes)
    confirm = loop.program.confirm if tc.stop_confirm_episodes > tc.eval_episodes else loop.program.evaluate
    ev = jax.device_get(confirm(ts.agent, loop.program.confirm_keys(i)))
    success = float(np.mean(ev["eval_success"]))
    held = bool(reached(success, tc.stop_at_success))  # 2 of 200 is 0.00999999978 in float32, and holds 0.01
    loop.confirmation.update(
        {
            "env_steps": env_steps,
            "episodes": episodes,
            "success": np.asarray(ev["eval_success"]).tolist(),
            "held": held,
        }
    )
    loop.log.say(
        f"stop check at {env_steps:,} env steps: success {success:.3f} over {episodes} "
        f"episodes per seed, {'at or above' if held else 'below'} train.stop_at_success="
        f"{tc.stop_at_success:g}; {'stopping' if held else 'training on'}"
    )
    return held


def _train(loop: _Loop, ts, start: int, stop_after: Optional[int], stop: StopRequest):
    """Train chunks start..; (chunks done, whether stop_at_success ended it, seconds training). Every chunk gets its
    record once its evaluation ends; the run's last chunks' evaluations are drained when it stops."""
    tc, n, t_train = loop.program.cfg.train, loop.program.n_chunks(), time.time()
    last, learned, save_all = start, False, not loop.program.cfg.checkpoint.save_buffer
    for i in range(start, n):
        ts, m, reported = _chunk(loop, ts, i)
        last = i + 1
        env_steps = int(np.asarray(m["env_steps"])[0])
        if i == start:
            steps0 = env_steps - loop.program.chunk_env_steps()
        loop.log.progress(_progress_record(loop, m), tc.total_env_steps, t_train, steps0, tc.stop_at_success)
        patient = reported and loop.last["streak"] >= tc.stop_patience
        learned = patient and last < n and _confirmed(loop, ts, i, env_steps)
        stopping = (stop_after is not None and last >= stop_after) or stop.signum is not None or learned
        saving = loop.ckpt.should_save(last, last == n or stopping)
        if last == n or stopping or (saving and save_all):  # a checkpoint without env states keeps no lanes
            _drain(loop, ts)
        if saving:
            meta = {
                "chunk": last,
                "first": loop.first,
                "wall_s": loop.wall_s(),
                "pending": pending_to_json(loop.pending),
            }
            loop.ckpt.save(last, ts, meta)
        if stopping:
            break
    return last, learned, time.time() - t_train


def _progress_record(loop: _Loop, m) -> Dict[str, Any]:
    """What the progress line shows after a chunk: its env steps, rate and training success, and the newest
    evaluation (of an earlier chunk's policy where evaluations overlap)."""
    rec, cur = loop.last["rec"], loop.pending[max(loop.pending)] if loop.pending else None
    out = dict(rec)
    if cur is not None:  # the newest chunk's own numbers
        out.update(
            env_steps=int(np.asarray(cur["m"]["env_steps"])[0]),
            env_steps_per_s=cur["rate"],
            train_success_mean=float(np.mean(cur["m"]["train_success"])),
            eval_env_steps=rec.get("env_steps"),
        )
    return out


def _chunk(loop: _Loop, ts, i: int):
    """(ts, training metrics, whether an evaluation was reported) of chunk ``i``: its record waits for its
    evaluation; FloatingPointError or RuntimeError, before the chunk is saved, where it went wrong."""
    t, cfg = time.time(), loop.program.cfg
    ts, m, ev = loop.program.train_chunk(ts, loop.program.eval_keys(i), np.int32(i))
    wait_ready((m, ev))  # a signal's handler speaks while the chunk runs
    m, ev = jax.device_get((m, ev))
    rate = loop.program.chunk_env_steps() * cfg.train.num_seeds / max(time.time() - t, 1e-9)
    loop.pending[i] = {"m": m, "wall_s": loop.wall_s(), "rate": rate}
    where = f"at chunk {i + 1} (env step {int(np.asarray(m['env_steps'])[0])}); the run stops here"
    todo = "Lower the learning rates or set agent.max_grad_norm, then resume"
    overflows = int(np.sum(m.get("physics_overflows", 0)))
    bad = nonfinite(m)
    if bad or overflows:
        reported = _report(loop, ev, strict=False)
        _drain(loop, ts, strict=False)  # every chunk up to this one gets its record
        loop.ckpt.wait()  # an earlier chunk's save completes first
    if bad:
        raise FloatingPointError(
            f"non-finite training metrics or parameters {bad} of seed(s) {nonfinite_seeds(m, bad)} of "
            f"{cfg.train.num_seeds} {where} and this chunk is not saved; the last good checkpoint in {loop.ckpt.dir} "
            f"is kept (chunk "
            f"{loop.ckpt.latest()}). {todo} from it with resume=<run dir>."
        )
    if overflows:
        raise RuntimeError(
            f"the physics engine ({engine_name(cfg.env)}) could not hold the contacts or constraint rows of "
            f"{overflows} env steps {where}; those steps were not the model's physics, so this chunk "
            f"is not saved (last good checkpoint: chunk {loop.ckpt.latest()} in {loop.ckpt.dir}). "
            f"Train it with env.backend=mjx, and report the scene: mjx_push.physics.mjx_warp.capacity "
            f"is meant to hold every contact it can make."
        )
    reported = _report(loop, ev)
    return ts, m, reported


def _report(loop: _Loop, ev, strict: bool = True) -> bool:
    """Write the record of the chunk whose evaluation ``ev`` is (host arrays, per seed), if it waits for one;
    whether it did. ``strict``: FloatingPointError where the evaluation is not finite."""
    tag = int(np.asarray(ev["eval_chunk"]).reshape(-1)[0])
    if tag not in loop.pending:  # a placeholder lane, or a chunk a drain reported
        return False
    p = loop.pending.pop(tag)
    ev = {k: v for k, v in ev.items() if k != "eval_chunk"}
    rec = chunk_record(tag, p["m"], ev, p["wall_s"], p["rate"])
    cfg = loop.program.cfg
    mark_reached(loop.first, rec, cfg)
    loop.log.write(rec)
    above = cfg.train.stop_at_success is not None and bool(reached(rec["eval_success_mean"], cfg.train.stop_at_success))
    loop.last.update(rec=rec, streak=loop.last["streak"] + 1 if above else 0)
    if strict and nonfinite(ev):
        raise FloatingPointError(
            f"non-finite evaluation metrics {nonfinite(ev)} at chunk {tag + 1} (env step {rec['env_steps']}); the "
            f"run stops here. Lower the learning rates or set agent.max_grad_norm, then resume from its last "
            f"checkpoint with resume=<run dir>."
        )
    return True


def _drain(loop: _Loop, ts, strict: bool = True) -> None:
    """Report the evaluations still in flight (their lanes run whole again), oldest first."""
    if not loop.pending or loop.program.drain is None:
        return
    evs = jax.device_get(loop.program.drain(ts))  # (S, L) leaves
    for j in np.argsort(np.asarray(evs["eval_chunk"])[0]):
        _report(loop, {k: np.asarray(v)[:, j] for k, v in evs.items()}, strict)
