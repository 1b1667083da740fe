"""One training process per run directory: an exclusive ``flock`` on ``<run_dir>/.train.lock``, which the kernel
drops however its holder ends (never stale). None where ``fcntl`` does not exist (Windows)."""

from __future__ import annotations

import contextlib
import os

from agents.errors import UsageError

LOCK_NAME = ".train.lock"


@contextlib.contextmanager
def held(run_dir: str):
    """Hold ``run_dir``'s training lock inside the block; UsageError where another process holds it."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    os.makedirs(run_dir, exist_ok=True)
    path = os.path.join(run_dir, LOCK_NAME)
    f = open(path, "a+")
    try:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            holder = f.read().strip() or "unknown"
            raise UsageError(
                f"{run_dir} is in use: another process (pid {holder}) is training that run. Wait for it "
                f"to end or stop it (kill -INT {holder}: it saves a checkpoint), then run again"
            )
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        yield
    finally:
        f.close()
