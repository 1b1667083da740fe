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
from agents.host.compile import Compiled, Compiles, matmul_precision
from agents.host.memory import check_fits
from agents.host.program import Program, build_program, local_train, with_device_count
from agents.host.report import (
    chunk_record,
    closing_lines,
    engine_name,
    mark_reached,
    nonfinite,
    opening_line,
    summary,
)
from agents.host.rundir.checkpoint import Checkpointer, last_complete
from agents.host.rundir.config import holds_run, write_run_config
from agents.host.rundir.metrics import RunLogger, RunWriteError, read_metrics, write_file
from agents.host.signals import CompileInterrupts, StopRequest, wait_ready


@dataclasses.dataclass(frozen=True)
class _Loop:
    """What the chunk loop reads; to ``first`` (when success first reached each level) and ``confirmation`` (the
    last stop check's evaluation) it adds."""

    program: Program
    compiled: Compiled
    ckpt: Checkpointer
    log: RunLogger
    first: Dict[str, Any]
    wall_s: Callable[[], float]  # the run's wall-clock so far, a resumed run's earlier time included
    confirmation: Dict[str, Any] = dataclasses.field(default_factory=dict)


def run(
    cfg: Config, run_dir: str, resume: bool = False, stream=None, stop_after_chunks: Optional[int] = None
) -> Dict[str, Any]:
    """The run's summary (``resume``: from its newest intact checkpoint). SIGTERM, SIGINT or ``stop_after_chunks``
    stop it after a chunk with a checkpoint; an unwritable file with RunWriteError naming the last checkpoint."""
    try:
        return _run(cfg, run_dir, resume, stream, stop_after_chunks)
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


def _run(cfg: Config, run_dir: str, resume: bool, stream, stop_after_chunks: Optional[int]) -> Dict[str, Any]:
    cfg = with_device_count(cfg)
    with matmul_precision(cfg.train.matmul_precision):
        program = build_program(cfg)
        check_fits(dataclasses.replace(cfg, train=local_train(cfg)), program.trainer.venv, program.spec)
        os.makedirs(run_dir, exist_ok=True)
        if not (resume and holds_run(run_dir)):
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
            compiled, ts, meta = _start(program, ckpt, resume, log.say, interrupt.raise_if_hit)
        start, offset = (int(meta["chunk"]), float(meta["wall_s"])) if meta else (0, 0.0)
        if meta or resume:
            log.truncate(start)
            log.say(
                f"resumed {run_dir} from the checkpoint after chunk {start}"
                if meta
                else f"no checkpoint in {run_dir}: starting from scratch"
            )
        compile_s = time.time() - t0
        loop = _Loop(
            program, compiled, ckpt, log, dict(meta["first"]) if meta else {}, lambda: offset + time.time() - t0
        )
        with StopRequest(log.stream).installed() as stop:  # also over the wait for the last checkpoint write
            try:
                log.say(opening_line(cfg, program.n_chunks(), program.chunk_env_steps(), compile_s))
                last, rec, learned, train_s = _train(loop, ts, start, stop_after_chunks, stop)
            except BaseException:
                ckpt.close(quiet=True)  # the error that ends the run is the one told
                log.close(quiet=True)
                raise
            try:
                ckpt.close()  # the last checkpoint's write ends here: a failed one is told
            finally:
                log.close(quiet=ckpt.failed)
    n = program.n_chunks()
    if start >= n:  # a finished run, resumed
        rec = (read_metrics(run_dir) or [{}])[-1]
    stopped_by = (stop.name or ("stop_at_success" if learned else None)) if last < n else None
    out = summary(
        cfg,
        rec,
        last,
        last >= n,
        stopped_by,
        loop.first,
        {"compile_s": compile_s, "train_s": train_s, "wall_s": loop.wall_s()},
    )
    out["stop_confirmation"] = loop.confirmation or None  # the last stop check (train.stop_confirm_episodes)
    write_file(os.path.join(run_dir, "summary.json"), json.dumps(out, indent=2))
    for line in closing_lines(out, cfg, run_dir, ckpt.dir, n):
        log.say(line)
    return out


def _start(program: Program, ckpt: Checkpointer, resume: bool, say, poll):
    """(compiled programs, first state, its checkpoint's host record or None); a whole-state checkpoint is read
    while the programs compile, so a damaged one is found at once."""
    compiles = Compiles(program)
    saved = resume and ckpt.latest() is not None
    whole = saved and program.cfg.checkpoint.save_buffer
    restored = ckpt.restore(compiles.shapes, warn=say) if whole else None
    compiled = compiles.wait(poll)
    if restored is None:
        ts = compiled.prefill(compiled.init(program.seed_keys()))
        if saved:  # the saved agent into a freshly prefilled state
            restored = ckpt.restore(ts, warn=say)
    ts, meta = restored or (ts, None)
    jax.block_until_ready(ts)
    return compiled, ts, meta


def _confirmed(loop: _Loop, ts, i: int, rec: Dict[str, Any]) -> bool:
    """Whether an evaluation of train.stop_confirm_episodes other episodes holds stop_at_success too (True where
    the chunk's own evaluation has at least as many); the line it prints says what it found."""
    tc = loop.program.cfg.train
    if tc.stop_confirm_episodes <= tc.eval_episodes:
        return True
    ev = jax.device_get(loop.program.confirm(ts.agent, loop.program.confirm_keys(i)))
    success = float(np.mean(ev["eval_success"]))
    held = success >= tc.stop_at_success
    loop.confirmation.update(
        {
            "env_steps": rec["env_steps"],
            "episodes": tc.stop_confirm_episodes,
            "success": np.asarray(ev["eval_success"]).tolist(),
            "held": held,
        }
    )
    loop.log.say(
        f"stop check at {rec['env_steps']:,} env steps: success {success:.3f} over {tc.stop_confirm_episodes} "
        f"episodes per seed, {'at or above' if held else 'below'} train.stop_at_success="
        f"{tc.stop_at_success:g}; {'stopping' if held else 'training on'}"
    )
    return held


def _train(loop: _Loop, ts, start: int, stop_after: Optional[int], stop: StopRequest):
    """Train chunks start..; (chunks done, last record, whether stop_at_success ended it, seconds training)."""
    tc, n, t_train = loop.program.cfg.train, loop.program.n_chunks(), time.time()
    last, rec, streak, learned = start, {}, 0, False
    for i in range(start, n):
        ts, rec = _chunk(loop, ts, i)
        last = i + 1
        if i == start:
            steps0 = rec["env_steps"] - loop.program.chunk_env_steps()
        loop.log.progress(rec, tc.total_env_steps, t_train, steps0)
        above = tc.stop_at_success is not None and rec["eval_success_mean"] >= tc.stop_at_success
        streak = streak + 1 if above else 0
        learned = streak >= tc.stop_patience and last < n and _confirmed(loop, ts, i, rec)
        stopping = (stop_after is not None and last >= stop_after) or stop.signum is not None or learned
        if loop.ckpt.should_save(last, last == n or stopping):
            loop.ckpt.save(last, ts, {"chunk": last, "first": loop.first, "wall_s": rec["wall_s"]})
        if stopping:
            break
    return last, rec, learned, time.time() - t_train


def _chunk(loop: _Loop, ts, i: int):
    """(ts, record) of chunk ``i`` and its evaluation; FloatingPointError, before it is saved, where not finite."""
    t, cfg = time.time(), loop.program.cfg
    ts, m = loop.compiled.train_chunk(ts)
    ev = loop.compiled.evaluate(ts.agent, loop.program.eval_keys(i))
    wait_ready((m, ev))  # a signal's handler speaks while the chunk runs
    m, ev = jax.device_get((m, ev))
    rate = loop.program.chunk_env_steps() * cfg.train.num_seeds / max(time.time() - t, 1e-9)
    rec = chunk_record(i, m, ev, loop.wall_s(), rate)
    where = f"at chunk {i + 1} (env step {rec['env_steps']}); the run stops here"
    todo = "Lower the learning rates or set agent.max_grad_norm, then resume"
    if nonfinite(m):
        loop.log.write(rec)
        loop.ckpt.wait()  # an earlier chunk's save completes first
        raise FloatingPointError(
            f"non-finite training metrics or parameters {nonfinite(m)} {where} and this chunk is "
            f"not saved; the last good checkpoint in {loop.ckpt.dir} is kept (chunk "
            f"{loop.ckpt.latest()}). {todo} from it with resume=<run dir>."
        )
    overflows = int(np.sum(m.get("physics_overflows", 0)))
    if overflows:
        loop.log.write(rec)
        loop.ckpt.wait()
        raise RuntimeError(
            f"the physics engine ({engine_name(cfg.env)}) could not hold the contacts or constraint rows of "
            f"{overflows} env steps {where}; those steps were not the model's physics, so this chunk "
            f"is not saved (last good checkpoint: chunk {loop.ckpt.latest()} in {loop.ckpt.dir}). "
            f"Train it with env.backend=mjx, and report the scene: mjx_push.physics.mjx_warp.capacity "
            f"is meant to hold every contact it can make."
        )
    mark_reached(loop.first, rec, cfg)
    loop.log.write(rec)
    if nonfinite(ev):
        raise FloatingPointError(
            f"non-finite evaluation metrics {nonfinite(ev)} {where}. {todo} from its last "
            f"checkpoint with resume=<run dir>."
        )
    return ts, rec
