"""A run's metrics, written and read: JSONL and CSV records, TensorBoard events and W&B, console progress;
``read_metrics`` for every reader. A file of the run that cannot be written raises ``RunWriteError`` (``files``)."""

from __future__ import annotations

import contextlib
import csv
import gzip
import importlib.util
import io
import json
import math
import os
import sys
import threading
import time
import uuid
from typing import Any, Dict, List, Optional

from agents.host.rundir.files import RunWriteError, append_text, os_reason, write_file


def _plain(v):
    if hasattr(v, "tolist"):
        v = v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def complete_lines(f) -> List[str]:
    """The non-blank lines of an append-only log ``f`` that their writer finished (ending in a newline)."""
    lines = f.read().splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    return [l for l in lines if l.strip()]


def is_complete(run_dir: str, total_env_steps: Optional[int] = None) -> bool:
    """Whether a run's summary.json says it trained to the end (of ``total_env_steps``, where given: a resume
    that raises it trains a complete run on)."""
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            s = json.load(f)
    except (OSError, ValueError):
        return False
    if not s.get("complete"):
        return False
    steps = s.get("env_steps")
    return total_env_steps is None or (isinstance(steps, int) and steps >= total_env_steps)


@contextlib.contextmanager
def tee(stream, path: str):
    """A stream writing to ``stream`` and appending to ``path``; a failed file write raises RunWriteError once."""
    try:
        t = _Tee(stream, open(path, "a"))
    except OSError as e:
        raise RunWriteError(path, os_reason(e)) from None
    try:
        yield t
    except BaseException:
        t.close(quiet=True)
        raise
    t.close()


class _Tee:
    def __init__(self, stream, file):
        self.stream, self.file, self.failed = stream, file, False

    def _to_file(self, op, *args):
        if self.failed:
            return
        try:
            op(*args)
        except OSError as e:
            self.failed = True
            raise RunWriteError(self.file.name, os_reason(e)) from None

    def write(self, s):
        self.stream.write(s)
        self._to_file(self.file.write, s)

    def flush(self):
        self.stream.flush()
        self._to_file(self.file.flush)

    def close(self, quiet: bool = False):
        """Close the file; ``quiet``: a failed flush is not raised."""
        try:
            self._to_file(self.file.flush)
        except RunWriteError:
            if not quiet:
                raise
        finally:
            try:
                self.file.close()
            except OSError:
                pass  # the flush above told it, or is not to be told


def read_metrics(run_dir: str) -> List[Dict[str, Any]]:
    """The finished records of a run's metrics.jsonl (or metrics.jsonl.gz)."""
    path = os.path.join(run_dir, "metrics.jsonl")
    if not os.path.exists(path) and not os.path.exists(path + ".gz"):
        raise FileNotFoundError(f"{run_dir!r} holds no metrics.jsonl(.gz): it is not a run directory")
    f = open(path) if os.path.exists(path) else gzip.open(path + ".gz", "rt")
    with f:
        return [json.loads(l) for l in complete_lines(f)]


# Success rates arrive as float32 (0.47999998...): a mean of exactly 0.5 can sum to 0.49999999.
REACH_TOL = 1e-6


def reached(mean, thr):
    """Whether a success rate (scalar or array) counts as having reached threshold ``thr``."""
    import numpy as np

    return np.asarray(mean) >= thr - REACH_TOL


def _csv_text(fields: List[str], rows, header: bool = False) -> str:
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    if header:
        w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _import_hiding(name: str, hidden: str) -> None:
    """Import ``name`` while ``hidden`` cannot be imported (its ``import hidden`` takes the ImportError path)."""
    sys.modules[hidden] = None  # type: ignore[assignment]
    try:
        __import__(name)
    except Exception:  # noqa: BLE001 - told by the import that needs it
        pass
    finally:
        if sys.modules.get(hidden, 0) is None:
            del sys.modules[hidden]


def _import_tensorboardx() -> threading.Thread | None:
    """Start importing tensorboardX. Its writer imports PyTorch where it is installed (5-6 s, for torch tensors this
    logger never passes): there, tensorboardX is imported here at once with PyTorch hidden (under a second), unless
    PyTorch is already loaded; elsewhere in a thread, while the programs compile."""
    if "torch" not in sys.modules and importlib.util.find_spec("torch") is not None:
        _import_hiding("tensorboardX", "torch")
        return None
    return _import_in_thread("tensorboardX")


def _import_in_thread(name: str) -> threading.Thread:
    """A started daemon thread importing ``name``; a failure is told by the import that needs it."""

    def work():
        try:
            __import__(name)
        except Exception:  # noqa: BLE001
            pass

    t = threading.Thread(target=work, daemon=True, name=f"import-{name}")
    t.start()
    return t


class RunLogger:
    """One record per evaluation (per-seed lists and ``*_mean`` scalars) to metrics.jsonl, .csv and TensorBoard."""

    def __init__(
        self, run_dir: str, tensorboard: bool = True, stream=None, wandb: dict | None = None, config: dict | None = None
    ):
        self.run_dir = run_dir
        os.makedirs(run_dir, exist_ok=True)
        self.jsonl_path = os.path.join(run_dir, "metrics.jsonl")
        self.csv_path = os.path.join(run_dir, "metrics.csv")
        self.stream = stream or sys.stdout
        self._csv_fields: List[str] | None = None
        self._tb = None
        self._tensorboard = tensorboard
        self._purge_step = None
        # imported now, not at the first record in the middle of training
        self._tb_import = _import_tensorboardx() if tensorboard else None
        self._wandb = _start_wandb(run_dir, wandb, config) if wandb and wandb.get("enabled") else None

    def truncate(self, chunk: int) -> None:
        """Drop records after ``chunk``, TensorBoard's too (its purge step): a resumed run shows no step twice."""
        keep = []
        if os.path.exists(self.jsonl_path):
            with open(self.jsonl_path) as f:
                keep = [l for l in complete_lines(f) if json.loads(l).get("chunk", 0) <= chunk]
            write_file(self.jsonl_path, "".join(keep))
        if self._tensorboard:
            self._purge_step = max((int(json.loads(l).get("env_steps", 0)) for l in keep), default=0) + 1
        if os.path.exists(self.csv_path):
            with open(self.csv_path, newline="") as f:
                rows = list(csv.DictReader(complete_lines(f)))
            if rows:
                self._csv_fields = list(rows[0].keys())
                write_file(
                    self.csv_path,
                    _csv_text(self._csv_fields, (r for r in rows if int(r.get("chunk", 0)) <= chunk), True),
                )

    def write(self, record: Dict[str, Any]) -> None:
        rec = {k: _plain(v) for k, v in record.items()}
        append_text(self.jsonl_path, json.dumps(rec) + "\n")
        flat = {k: v for k, v in rec.items() if not isinstance(v, list)}
        header = False
        if self._csv_fields is None:
            self._csv_fields = list(flat)
            header = not os.path.exists(self.csv_path)
        append_text(self.csv_path, _csv_text(self._csv_fields, [flat], header))
        if self._tensorboard:
            step = int(rec.get("env_steps", 0))
            try:
                writer = self._writer()
                for k, v in flat.items():
                    if isinstance(v, (int, float)) and v is not None and k != "env_steps":
                        writer.add_scalar(k, v, step)
                self._writer().flush()
            except OSError as e:
                raise RunWriteError(e.filename or os.path.join(self.run_dir, "tb"), os_reason(e)) from None
        if self._wandb is not None:
            scalars = {k: v for k, v in flat.items() if isinstance(v, (int, float)) and v is not None}
            self._wandb.log(scalars, step=int(rec.get("env_steps", 0)))

    def say(self, msg: str) -> None:
        print(msg, file=self.stream, flush=True)

    def progress(
        self, rec: Dict[str, Any], total: int, start: float, start_steps: int = 0, stop_at: float | None = None
    ) -> None:
        """One progress line of ``rec`` (env_steps, env_steps_per_s, train_success_mean, and the newest evaluation:
        eval_success_mean, of the policy at eval_env_steps where that is earlier); the ETA to ``total`` from the rate
        since ``start`` and ``start_steps`` (this process's start), and that ``stop_at`` may end the run sooner."""
        done = int(rec["env_steps"])
        frac = min(done / max(total, 1), 1.0)
        elapsed = time.time() - start
        rate = (done - start_steps) / elapsed if elapsed > 0 else 0.0
        eta = max(total - done, 0) / rate if rate > 0 else float("nan")
        width = 20
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        success, at = rec.get("eval_success_mean"), rec.get("eval_env_steps")
        evaluated = "eval success -" if success is None else f"eval success {success:.3f}"
        if success is not None and at is not None and at != done:
            evaluated += f" (at {at:,})"
        sooner = "" if stop_at is None else f", sooner at eval success {stop_at:g}"
        msg = (
            f"[{bar}] {done:>9,}/{total:,} env steps | {evaluated}"
            f" | train success {rec['train_success_mean']:.3f} | {rec['env_steps_per_s']:,.0f} env steps/s"
            f" | {elapsed:6.0f}s training, ETA {_fmt(eta)}{sooner}"
        )
        print(msg, file=self.stream, flush=True)

    def _writer(self):
        """The TensorBoard writer, opened at the first record (after a resume's truncate)."""
        if self._tb is None:
            from tensorboardX import SummaryWriter

            # flushed per record here, where a failed write is told; a deep queue, so a dead writer cannot block
            self._tb = SummaryWriter(
                os.path.join(self.run_dir, "tb"),
                purge_step=self._purge_step,
                filename_suffix=f".{os.getpid()}.{time.time_ns()}",
                flush_secs=86400,
                max_queue=1000,
            )
        worker = getattr(getattr(self._tb.file_writer, "event_writer", None), "_worker", None)
        if worker is not None and not worker.is_alive():  # its write failed: the events would wait forever
            raise OSError("TensorBoard's event writer stopped at a failed write")
        return self._tb

    def close(self, quiet: bool = False):
        """Close TensorBoard's and W&B's writers; ``quiet``: a failed write is not raised."""
        try:
            if self._tb is not None:
                self._tb.close()
        except OSError as e:
            if not quiet:
                raise RunWriteError(e.filename or os.path.join(self.run_dir, "tb"), os_reason(e)) from None
        finally:
            if self._wandb is not None:
                self._wandb.finish()


def _start_wandb(run_dir: str, opts: dict, config: dict | None):
    """A Weights & Biases run in ``run_dir`` (offline by default); a resumed run continues it."""
    mode = opts.get("mode", "offline")
    try:
        import wandb
    except ImportError as e:
        raise ValueError("wandb.enabled=true needs the wandb package: pip install wandb") from e
    id_path = os.path.join(run_dir, "wandb_id")
    if os.path.exists(id_path):
        run_id = open(id_path).read().strip()
    else:
        run_id = uuid.uuid4().hex[:8]
        write_file(id_path, run_id)
    return wandb.init(
        project=opts.get("project", "mjx-push"),
        dir=run_dir,
        mode=mode,
        id=run_id,
        resume="allow",
        name=os.path.basename(os.path.normpath(run_dir)),
        config=config or {},
    )


def _fmt(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"
