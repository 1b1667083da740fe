"""Compilation: the run's programs compiled side by side (``Compiles``), how hard LLVM optimises each on the CPU
(``compiler_options``; docs/BENCHMARKS.md), and JAX's persistent compilation cache (``enable_cache``: reruns,
resumes, a multirun's jobs; keyed by JAX, never pruned; a directory that cannot be written is one warning line)."""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from typing import Any, Callable, Dict, Optional

OFF = ("null", "none", "off", "false", "0")  # e.g. MJX_PUSH_COMPILE_CACHE=null


def enable_cache(path: str | None, *, min_compile_secs: float = 1.0, stream=None) -> str | None:
    """Point the cache at ``path`` before the first compile; the directory, or None when off or unusable. Programs
    compiled in less than ``min_compile_secs`` are not stored."""
    if not path or str(path).strip().lower() in OFF:
        return None
    import jax  # here: a config error is told before JAX loads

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


OPTION = "xla_backend_optimization_level"
CPU_LEVELS = {"init": 0, "train_chunk": 1}  # the programs not listed keep XLA's default level


def compiler_options(platform: str, program: str) -> Optional[Dict[str, int]]:
    """``jax.jit``'s ``compiler_options`` for ``program`` on ``platform``: None where XLA's defaults apply."""
    if platform != "cpu" or program not in CPU_LEVELS or f"--{OPTION}" in os.environ.get("XLA_FLAGS", ""):
        return None
    return {OPTION: CPU_LEVELS[program]}


PRECISIONS = {"bf16_f32": "BF16_BF16_F32"}  # train.matmul_precision -> jax.default_matmul_precision's name


def matmul_precision(name: str):
    """Context to trace under a float32 matmul precision (train.matmul_precision); "default" keeps JAX's."""
    import jax

    return contextlib.nullcontext() if name == "default" else jax.default_matmul_precision(PRECISIONS.get(name, name))


class Compiles:
    """A program's (``agents.host.program.Program``) init, train_chunk, drain and prefill compiled side by side,
    each in a daemon thread (XLA releases the GIL), against ``shapes`` (init's state, which the others keep);
    ``wait(poll)`` returns the program with them compiled, evaluate and confirm its own (compiled when first
    called: a stop's check, an evaluation outside the loop)."""

    def __init__(self, program):
        import jax.numpy as jnp

        self._program, self._out, self._errors, self._threads = program, {}, [], []
        self._submit("init", program.init.lower(program.seed_keys()))
        self.shapes = program.state_shapes()
        self._submit("train_chunk", program.train_chunk.lower(self.shapes, program.eval_keys(0), jnp.int32(0)))
        if program.drain is not None:
            self._submit("drain", program.drain.lower(self.shapes))
        self._submit("prefill", program.prefill.lower(self.shapes))

    def _submit(self, name: str, lowered) -> None:
        def work():
            try:
                self._out[name] = lowered.compile()
            except BaseException as e:  # noqa: BLE001 - raised again by wait, in the caller's thread
                self._errors.append(e)

        t = threading.Thread(target=work, daemon=True, name=f"compile-{name}")
        t.start()
        self._threads.append(t)

    def wait(self, poll: Callable[[], Any] = lambda: None):
        """The program with its programs compiled, calling ``poll`` (it may raise) while waiting; raises the first
        compile error."""
        for t in self._threads:
            while t.is_alive():
                t.join(0.1)
                poll()
        if self._errors:
            raise self._errors[0]
        return self._program._replace(**self._out)
