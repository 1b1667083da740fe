"""JAX's persistent compilation cache for the product's entry points.

A run compiles four programs (init, prefill, chunk, evaluate); XLA's part of that is the bulk of a
run's start-up (the CPU smoke run: 57 s without the cache, 21 s from it, docs/BENCHMARKS.md). With the
cache on, a program already compiled once for the same shapes, settings, JAX version and device kind
is read from disk instead: reruns, resumes after preemption, and the jobs of a multirun sweep that
share shapes start faster. On GPUs XLA's autotuning results are kept there too. Entries are keyed by
JAX itself, so a change of code, flags or versions compiles anew; nothing is ever read stale. The
directory is not pruned (JAX's size limit needs the extra `filelock` package); delete it to clear it.

The cache is an optimisation only: a directory that cannot be created or written is reported in one
line and the run goes on without it.
"""

from __future__ import annotations

import os
import sys

OFF = ("null", "none", "off", "false", "0")  # values that turn the cache off (e.g. from MJX_PUSH_COMPILE_CACHE)



def enable(path: str | None, *, min_compile_secs: float = 1.0, stream=None) -> str | None:
    """Point JAX's persistent compilation cache at ``path`` (``~`` expanded); return the directory
    used, or None when off (``path`` empty, None or one of ``OFF``: JAX's own ``JAX_COMPILATION_CACHE_DIR``,
    if set, still applies) or unusable (a one-line warning on ``stream``, default stderr).

    Programs that compiled in less than ``min_compile_secs`` are not stored. Call before the first
    compile; JAX reads the setting when it first uses the cache.
    """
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
