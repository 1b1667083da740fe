"""How hard LLVM optimises each training program on the CPU (docs/BENCHMARKS.md): init (runs once) at 0, the chunk
at 1 (as fast, compiled sooner), prefill and evaluate at XLA's default; a level in ``XLA_FLAGS`` applies to all."""

from __future__ import annotations

import os
from typing import Dict, Optional

OPTION = "xla_backend_optimization_level"
CPU_LEVELS = {"init": 0, "train_chunk": 1}  # the programs not listed keep XLA's default level


def compiler_options(platform: str, program: str) -> Optional[Dict[str, int]]:
    """``jax.jit``'s ``compiler_options`` for ``program`` on ``platform``: None where XLA's defaults apply."""
    if platform != "cpu" or program not in CPU_LEVELS or f"--{OPTION}" in os.environ.get("XLA_FLAGS", ""):
        return None
    return {OPTION: CPU_LEVELS[program]}
