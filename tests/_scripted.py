"""Shared geometry of the scripted policies in the env tests."""

from typing import NamedTuple

import jax
import jax.numpy as jnp


class GoalLine(NamedTuple):
    u: jax.Array  # (..., 2) unit direction from the object to the goal
    perp: jax.Array  # (..., 2) u turned by +90 degrees
    rel: jax.Array  # (..., 2) ee minus object
    dist: jax.Array  # (..., 1) object-goal distance
    along: jax.Array  # (..., 1) rel along u (negative: behind the object)
    lat: jax.Array  # (..., 1) rel across u


def goal_line_frame(ee, obj, goal) -> GoalLine:
    """The ee's position in the frame of the object-to-goal line (xy only)."""
    d = goal[..., :2] - obj[..., :2]
    dist = jnp.linalg.norm(d, axis=-1, keepdims=True)
    u = d / (dist + 1e-9)
    perp = jnp.stack([-u[..., 1], u[..., 0]], axis=-1)
    rel = ee[..., :2] - obj[..., :2]
    return GoalLine(u, perp, rel, dist, jnp.sum(rel * u, -1, keepdims=True), jnp.sum(rel * perp, -1, keepdims=True))
