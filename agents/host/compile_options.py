"""XLA compile options of the training programs on the CPU: how hard LLVM optimises each one.

On the CPU, LLVM's optimisation of the networks' update code is most of a training program's
compile time, and it buys that code nothing measurable at level 1 instead of XLA's default
(docs/BENCHMARKS.md, "Compile time on the CPU"):

- ``init`` runs once, so it compiles at level 0: 1-1.5 s of CPU instead of 11-12 s (the smoke
  presets, point and push);
- ``train_chunk`` compiles at level 1: 8 s of CPU instead of 23 s (point smoke), 40 s instead of
  52 s (push smoke), and it runs as fast (``preset=cpu``'s push chunk: 10.66 s at level 1, 10.65 s
  at level 2);
- ``prefill`` and ``evaluate`` keep the default: they are mostly MJX, whose compile level 1 does not
  shorten, and level 0, which does, runs them about 5 times slower (push smoke prefill: 8.1 s
  instead of 1.5 s).

GPUs and other backends keep XLA's defaults. An ``--xla_backend_optimization_level`` of the user's
in ``XLA_FLAGS`` applies to every program instead.
"""

from __future__ import annotations

import os
from typing import Dict, Optional

OPTION = "xla_backend_optimization_level"
CPU_LEVELS = {"init": 0, "train_chunk": 1}  # the programs not listed keep XLA's default level


def compiler_options(platform: str, program: str) -> Optional[Dict[str, int]]:
    """``jax.jit(..., compiler_options=...)`` for ``program`` (init, prefill, train_chunk or evaluate)
    on ``platform`` (a JAX platform name): None where XLA's defaults apply."""
    if platform != "cpu" or program not in CPU_LEVELS or f"--{OPTION}" in os.environ.get("XLA_FLAGS", ""):
        return None
    return {OPTION: CPU_LEVELS[program]}
