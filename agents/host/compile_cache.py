"""JAX's persistent compilation cache (reruns, resumes, a multirun's jobs), keyed by JAX, never pruned; an
optimisation only: a directory that cannot be written is one warning line."""

from __future__ import annotations

import os
import sys

OFF = ("null", "none", "off", "false", "0")  # e.g. MJX_PUSH_COMPILE_CACHE=null


def enable(path: str | None, *, min_compile_secs: float = 1.0, stream=None) -> str | None:
    """Point the cache at ``path`` before the first compile; the directory, or None when off or unusable. Programs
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
        print(
            f"warning: compile_cache={path} is not usable ({e}); compiling without the cache "
            f"(set compile_cache=null to silence this, or to a writable directory)",
            file=stream or sys.stderr,
            flush=True,
        )
        return None
    jax.config.update("jax_compilation_cache_dir", directory)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_secs))
    return directory
