"""JAX's persistent compilation cache: a program compiled once for the same shapes, settings, JAX
version and device kind is read from disk (reruns, resumes, a multirun's jobs). JAX keys the
entries, so nothing is read stale; the directory is never pruned. An optimisation only: a directory
that cannot be written is reported in one line and the run goes on without it."""

from __future__ import annotations

import os
import sys

OFF = ("null", "none", "off", "false", "0")  # e.g. MJX_PUSH_COMPILE_CACHE=null


def enable(path: str | None, *, min_compile_secs: float = 1.0, stream=None) -> str | None:
    """Point the cache at ``path`` (``~`` expanded) before the first compile; the directory used, or
    None when off (``path`` empty or in ``OFF``) or unusable (one warning line on ``stream``). Programs
    compiled in less than ``min_compile_secs`` are not stored."""
    if not path or str(path).strip().lower() in OFF:
        return None
    import jax

    directory = os.path.abspath(os.path.expanduser(str(path)))
    try:
        os.makedirs(directory, exist_ok=True)
        if not os.access(directory, os.W_OK | os.X_OK):
            raise PermissionError(f"no write permission for {directory}")
    except OSError as e:
        print(f"warning: compile_cache={path} is not usable ({e}); compiling without the cache "
              f"(set compile_cache=null to silence this, or to a writable directory)",
              file=stream or sys.stderr, flush=True)
        return None
    jax.config.update("jax_compilation_cache_dir", directory)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_secs))
    return directory
