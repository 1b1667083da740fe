"""Checkpoints with orbax, atomic, the last K kept: every seed's TrainState (less buffer and env states where
``save_buffer=false``) and the loop's state as JSON. A refused write raises RunWriteError and leaves no step."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import warnings
from typing import Any, Dict, Optional, Tuple

import jax
import numpy as np
import orbax.checkpoint as ocp

from agents.config import CheckpointConfig
from agents.errors import UsageError
from agents.host.rundir.files import RunWriteError, os_reason


class _QuietSaveErrors(logging.Filter):
    """Drops orbax's ERROR records of a failed write: the Checkpointer raises it as one RunWriteError."""

    def filter(self, record):
        return not (record.levelno == logging.ERROR and f"{os.sep}orbax{os.sep}" in record.pathname)


_QUIET = _QuietSaveErrors()


def _drop_late_callbacks(hook):
    """``sys.unraisablehook`` without TensorStore's 'Event loop is closed' after a failed orbax save."""

    def unraisable(u):
        if not (u.exc_type is RuntimeError and str(u.exc_value) == "Event loop is closed"):
            hook(u)

    unraisable.drops_late_callbacks = True
    return unraisable


def _first_line(e: Exception) -> str:
    lines = [l for l in str(e).splitlines() if l.strip()]
    return f"{type(e).__name__}: {lines[0][:200]}" if lines else type(e).__name__


def _saved_part(ts, save_buffer: bool):
    return (
        ts
        if save_buffer
        else {"agent": ts.agent, "key": ts.key, "env_steps": ts.env_steps, "grad_steps": ts.grad_steps}
    )


def _flat(tree) -> Dict[str, Any]:
    """Leaves by path, without zero-size arrays (orbax refuses them; mjx.Data has some)."""
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {jax.tree_util.keystr(p): x for p, x in leaves if int(np.prod(x.shape)) > 0}


def _unflat(template, flat: Dict[str, Any]):
    leaves, treedef = jax.tree_util.tree_flatten_with_path(template)
    out = [
        flat[jax.tree_util.keystr(p)] if jax.tree_util.keystr(p) in flat else np.zeros(x.shape, x.dtype)
        for p, x in leaves
    ]
    return jax.tree_util.tree_unflatten(treedef, out)


def _as_dict_path(key: str) -> str:
    """'.agent.x' (a TrainState's path) -> "['agent'].x" (the same leaf's path in a dict)."""
    for name in ("agent", "env_steps"):
        if key.startswith("." + name):
            return f"['{name}']" + key[len(name) + 1 :]
    return key


def last_complete(ckpt_dir: str) -> Optional[int]:
    """The step of the newest complete checkpoint in ``ckpt_dir`` (a failed write leaves none), or None."""
    steps = [int(n) for n in os.listdir(ckpt_dir) if n.isdigit()] if os.path.isdir(ckpt_dir) else []
    return max(steps, default=None)


class Checkpointer:
    def __init__(self, run_dir: str, cfg: CheckpointConfig):
        logging.getLogger("absl").setLevel(logging.WARNING)  # orbax logs every save step at INFO
        if _QUIET not in logging.getLogger("absl").filters:
            logging.getLogger("absl").addFilter(_QUIET)
        if not getattr(sys.unraisablehook, "drops_late_callbacks", False):
            sys.unraisablehook = _drop_late_callbacks(sys.unraisablehook)
        # a save that fails before it starts writing drops orbax's coroutines unawaited
        warnings.filterwarnings("ignore", r"coroutine '.*' was never awaited", RuntimeWarning, r"orbax\.")
        self.cfg = cfg
        self.dir = os.path.join(os.path.abspath(run_dir), "checkpoints")
        self._writing = None  # the step whose asynchronous write may not have ended
        self.failed = False
        self.mgr = ocp.CheckpointManager(
            self.dir,
            options=ocp.CheckpointManagerOptions(
                max_to_keep=cfg.keep,
                create=True,
                # what a run killed mid-save leaves (<step>.orbax-checkpoint-tmp*) goes at the resume
                cleanup_tmp_directories=True,
            ),
        )

    def latest(self) -> Optional[int]:
        return self.mgr.latest_step()

    def should_save(self, chunk: int, last: bool) -> bool:
        return last or (self.cfg.every_chunks > 0 and chunk % self.cfg.every_chunks == 0)

    def save(self, chunk: int, ts, meta: Dict[str, Any]) -> None:
        """Start writing checkpoint ``chunk`` asynchronously, after the previous write; RunWriteError if refused."""
        self.wait()
        part = _flat(_saved_part(ts, self.cfg.save_buffer))
        with self._writes(chunk):
            self.mgr.save(
                chunk, args=ocp.args.Composite(state=ocp.args.StandardSave(part), meta=ocp.args.JsonSave(meta))
            )
        self._writing = chunk

    @contextlib.contextmanager
    def _writes(self, step: Optional[int]):
        """An error of the system's in writing ``step`` as RunWriteError naming it; any other error as is."""
        try:
            yield
        except Exception as e:  # noqa: BLE001 - orbax and TensorStore raise OSError, ValueError, ... for a refused write
            reason = os_reason(e)
            if reason is None:
                raise
            self.failed = True
            raise RunWriteError(self.dir if step is None else os.path.join(self.dir, str(step)), reason) from None

    def restore(self, ts_template, warn=None) -> Tuple[Any, Dict[str, Any]]:
        """(state, meta) of the newest intact checkpoint, in ``ts_template``'s structure; newer unreadable ones are
        removed, with one line to ``warn``; UsageError if none can be read."""
        part = _saved_part(ts_template, self.cfg.save_buffer)
        abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, _flat(part))
        newest = self.latest()
        steps = sorted((t for t in self.mgr.all_steps() if newest is not None and t <= newest), reverse=True)
        skipped = []
        for step in steps:
            try:
                out = self.mgr.restore(
                    step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract), meta=ocp.args.JsonRestore())
                )
            except ValueError as e:
                if "structures do not match" in str(e):
                    raise self._layout_error(
                        step,
                        "resume: the checkpoint {} holds a training state with other fields",
                        "Resume it with the code it was written with, or start a new run. ",
                        e,
                    ) from e
                skipped.append((step, e))
                continue
            except Exception as e:  # noqa: BLE001 - orbax / TensorStore raise many kinds for a damaged file
                skipped.append((step, e))
                continue
            if skipped:
                for bad, _ in skipped:
                    self.mgr.delete(bad)
                names = ", ".join(f"chunk {b}" for b, _ in skipped)
                (warn or print)(
                    f"warning: the checkpoint(s) after {names} could not be read ({_first_line(skipped[0][1])}) "
                    f"and were removed; continuing from the one after chunk {step}"
                )
            state, meta = _unflat(part, dict(out.state)), out.meta
            if not self.cfg.save_buffer:
                state = ts_template.replace(**state)
            return state, meta
        raise UsageError(
            f"resume: no checkpoint in {self.dir} can be read (tried chunks {', '.join(map(str, steps))}; "
            f"{_first_line(skipped[-1][1]) if skipped else 'none saved'}); start the run again in a new "
            f"directory"
        )

    def restore_agent(self, ts_template) -> Tuple[Any, Any]:
        """(agent state, env_steps) of the latest checkpoint, read without buffer and env states."""
        part = {"agent": ts_template.agent, "env_steps": ts_template.env_steps}
        want = {
            k: v
            for k, v in _flat(_saved_part(ts_template, self.cfg.save_buffer)).items()
            if k.startswith(("['agent']", ".agent", "['env_steps']", ".env_steps"))
        }
        abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, want)
        step = self.latest()
        reader = ocp.CheckpointManager(self.dir)  # its own: self.mgr's "state" item is bound to StandardRestore
        try:
            out = reader.restore(
                step,
                args=ocp.args.Composite(
                    state=ocp.args.PyTreeRestore(
                        abstract,
                        restore_args=ocp.checkpoint_utils.construct_restore_args(abstract),
                        partial_restore=True,
                    )
                ),
            )
        except (ValueError, KeyError) as e:
            raise self._layout_error(step, "the checkpoint {} has an agent state of another layout", "", e) from e
        finally:
            reader.close()
        flat = {_as_dict_path(k): v for k, v in dict(out.state).items()}
        got = _unflat(part, flat)
        return got["agent"], got["env_steps"]

    def _layout_error(self, step, what: str, todo: str, e: Exception) -> ValueError:
        """The error for a checkpoint whose state layout is not the one this code builds."""
        lines = str(e).splitlines() or [type(e).__name__]
        return ValueError(
            f"{what.format(os.path.join(self.dir, str(step)))} than this version of the code builds (it was "
            f"written by an older or newer version, or with other settings). {todo}"
            f"orbax says: {lines[0]} {' '.join(lines[1:4])}".rstrip()
        )

    def wait(self) -> None:
        """Until the asynchronous write of the last save is complete; RunWriteError where it failed."""
        with self._writes(self._writing):
            self.mgr.wait_until_finished()
        self._writing = None

    def close(self, quiet: bool = False) -> None:
        """Wait for the last write and close; ``quiet``: a failed write is not raised (another error ends the run)."""
        try:
            self.wait()
        except RunWriteError:
            if not quiet:
                raise
        finally:
            try:
                self.mgr.close()
            except Exception:  # noqa: BLE001 - a write that failed, already told or not to be told
                if not (quiet or self.failed):
                    raise
