"""A run's metrics, written and read: JSONL and CSV records, TensorBoard events and W&B, console
progress; ``read_metrics`` for every reader (the runner on resume, plot, the tests)."""

from __future__ import annotations

import contextlib
import csv
import gzip
import io
import json
import math
import os
import sys
import time
import uuid
from typing import Any, Dict, List


def _plain(v):
    if hasattr(v, "tolist"):
        v = v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def complete_lines(f) -> List[str]:
    """The non-blank lines of an append-only log file ``f`` that their writer finished (a last line
    without its newline is being written, or was cut off by a crash)."""
    lines = f.read().splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    return [l for l in lines if l.strip()]


def is_complete(run_dir: str) -> bool:
    """Whether a run's summary.json says it trained to the end."""
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            return bool(json.load(f).get("complete"))
    except (OSError, ValueError):
        return False


@contextlib.contextmanager
def tee(stream, path: str):
    """A stream that writes to ``stream`` and appends to the file ``path`` (a run's train.log)."""
    with open(path, "a") as f:
        yield _Tee(stream, f)


class _Tee:
    def __init__(self, stream, file):
        self.stream, self.file = stream, file

    def write(self, s):
        self.stream.write(s)
        self.file.write(s)

    def flush(self):
        self.stream.flush()
        self.file.flush()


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


def _append(path: str, text: str) -> None:
    """Append ``text`` in one write call, so that a killed process leaves whole lines."""
    data = memoryview(text.encode())
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        while data:
            data = data[os.write(fd, data):]
    finally:
        os.close(fd)


def _csv_text(fields: List[str], rows, header: bool = False) -> str:
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    if header:
        w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


class RunLogger:
    """Writes one record per evaluation to ``metrics.jsonl`` and ``metrics.csv`` and TensorBoard.

    Records hold per-seed lists (``eval_success: [s0, s1, ...]``) plus ``*_mean`` scalars.
    """

    def __init__(self, run_dir: str, tensorboard: bool = True, stream=None, wandb: dict | None = None,
                 config: dict | None = None):
        self.run_dir = run_dir
        os.makedirs(run_dir, exist_ok=True)
        self.jsonl_path = os.path.join(run_dir, "metrics.jsonl")
        self.csv_path = os.path.join(run_dir, "metrics.csv")
        self.stream = stream or sys.stdout
        self._csv_fields: List[str] | None = None
        self._tb = None
        self._tensorboard = tensorboard
        self._purge_step = None  # set by truncate: TensorBoard drops earlier-written events from this step on
        self._wandb = _start_wandb(run_dir, wandb, config) if wandb and wandb.get("enabled") else None

    def truncate(self, chunk: int) -> None:
        """Drop records after ``chunk``, TensorBoard's too (its purge step), so a resumed run shows no
        step twice."""
        keep = []
        if os.path.exists(self.jsonl_path):
            with open(self.jsonl_path) as f:
                keep = [l for l in complete_lines(f) if json.loads(l).get("chunk", 0) <= chunk]
            with open(self.jsonl_path + ".tmp", "w") as f:
                f.writelines(keep)
            os.replace(self.jsonl_path + ".tmp", self.jsonl_path)
        if self._tensorboard:
            self._purge_step = max((int(json.loads(l).get("env_steps", 0)) for l in keep), default=0) + 1
        if os.path.exists(self.csv_path):
            with open(self.csv_path, newline="") as f:
                rows = list(csv.DictReader(complete_lines(f)))
            if rows:
                self._csv_fields = list(rows[0].keys())
                with open(self.csv_path + ".tmp", "w", newline="") as f:
                    f.write(_csv_text(self._csv_fields, (r for r in rows if int(r.get("chunk", 0)) <= chunk), True))
                os.replace(self.csv_path + ".tmp", self.csv_path)

    def write(self, record: Dict[str, Any]) -> None:
        rec = {k: _plain(v) for k, v in record.items()}
        _append(self.jsonl_path, json.dumps(rec) + "\n")
        flat = {k: v for k, v in rec.items() if not isinstance(v, list)}
        header = False
        if self._csv_fields is None:
            self._csv_fields = list(flat)
            header = not os.path.exists(self.csv_path)
        _append(self.csv_path, _csv_text(self._csv_fields, [flat], header))
        if self._tensorboard:
            step = int(rec.get("env_steps", 0))
            for k, v in flat.items():
                if isinstance(v, (int, float)) and v is not None and k != "env_steps":
                    self._writer().add_scalar(k, v, step)
            self._writer().flush()
        if self._wandb is not None:
            scalars = {k: v for k, v in flat.items() if isinstance(v, (int, float)) and v is not None}
            self._wandb.log(scalars, step=int(rec.get("env_steps", 0)))

    def say(self, msg: str) -> None:
        print(msg, file=self.stream, flush=True)

    def progress(self, rec: Dict[str, Any], total: int, start: float, start_steps: int = 0) -> None:
        """One progress line; the ETA is the rate since ``start`` / ``start_steps`` (when and where this
        process began training) applied to the steps left."""
        done = int(rec["env_steps"])
        frac = min(done / max(total, 1), 1.0)
        elapsed = time.time() - start
        rate = (done - start_steps) / elapsed if elapsed > 0 else 0.0
        eta = max(total - done, 0) / rate if rate > 0 else float("nan")
        width = 20
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        msg = (
            f"[{bar}] {done:>9,}/{total:,} env steps | eval success {rec['eval_success_mean']:.3f}"
            f" | train success {rec['train_success_mean']:.3f} | {rec['env_steps_per_s']:,.0f} env steps/s"
            f" | {elapsed:6.0f}s training, ETA {_fmt(eta)}"
        )
        print(msg, file=self.stream, flush=True)

    def _writer(self):
        """The TensorBoard writer, opened at the first record (after a resume's truncate), its file name
        unique per writer."""
        if self._tb is None:
            from tensorboardX import SummaryWriter

            self._tb = SummaryWriter(os.path.join(self.run_dir, "tb"), purge_step=self._purge_step,
                                     filename_suffix=f".{os.getpid()}.{time.time_ns()}")
        return self._tb

    def close(self):
        if self._tb is not None:
            self._tb.close()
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
        with open(id_path, "w") as f:
            f.write(run_id)
    return wandb.init(project=opts.get("project", "mjx-push"), dir=run_dir, mode=mode, id=run_id,
                      resume="allow", name=os.path.basename(os.path.normpath(run_dir)), config=config or {})


def _fmt(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(seconds), 60)
    h, m = divmod(m, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"
