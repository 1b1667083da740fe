"""How hard LLVM optimises each training program on the CPU: ``init`` runs once (level 0), the
chunk runs as fast at level 1 and compiles sooner, prefill and evaluate (mostly MJX) keep XLA's
default (docs/BENCHMARKS.md, "LLVM optimisation level per program"). Other platforms keep XLA's
defaults; an ``--xla_backend_optimization_level`` in ``XLA_FLAGS`` applies to every program."""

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
