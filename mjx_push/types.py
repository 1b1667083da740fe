"""State containers shared by every task."""

from __future__ import annotations

from typing import Any, Dict

import jax
from flax import struct


@struct.dataclass
class EnvState:
    """One environment instance (a leading batch axis is added by VecEnv).
    data:       physics state (mjx.Data, or a task's own pytree)
    obs:        {"observation": (O,), "achieved_goal": (G,), "desired_goal": (G,)} float32
    reward:     f32 reward of the step that produced this state
    terminated: episode ended by the task (success, physics fault): no bootstrap
    truncated:  episode ended by the time limit: bootstrap
    step:       int32 control steps taken in this episode
    key:        PRNG key owned by this instance
    info:       {"is_success": bool, "nonfinite": bool, ...}
    metrics:    dict of f32 scalars
    """

    data: Any
    obs: Dict[str, jax.Array]
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    step: jax.Array
    key: jax.Array
    info: Dict[str, Any] = struct.field(default_factory=dict)
    metrics: Dict[str, jax.Array] = struct.field(default_factory=dict)
