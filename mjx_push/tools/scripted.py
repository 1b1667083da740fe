"""A stateless scripted pusher, the yardstick of FrankaPush's episode-level figures (docs/ENV.md): from behind
the cube on its line to the goal, push along it at ``push_step`` m per control step (every move capped so),
lift and re-align when off the line. Pure, batched over leading axes:
``action = scripted_push(obs, 0.03, env.cfg.action_scale)``."""

from __future__ import annotations

import jax.numpy as jnp

Z_HIGH = 0.07  # m, travel height above the cube
Z_LOW = 0.015  # m, pushing height of the ee centre
STANDOFF = 0.045  # m, ee centre behind the cube centre before a push
LAT_TOL = 0.012  # m, lateral offset from the cube-goal line that ends a push


def _goal_line(ee, cube, goal):
    d = goal[..., :2] - cube[..., :2]
    dist = jnp.linalg.norm(d, axis=-1, keepdims=True)
    u = d / (dist + 1e-9)
    perp = jnp.stack([-u[..., 1], u[..., 0]], axis=-1)
    rel = ee[..., :2] - cube[..., :2]
    return u, perp, dist, jnp.sum(rel * u, -1, keepdims=True), jnp.sum(rel * perp, -1, keepdims=True)


def scripted_push(obs: dict, push_step: float, action_scale: float):
    """obs: the env's observation dict (leading axes allowed) -> action (..., 3) in [-1, 1], which the env scales
    by ``action_scale`` (m per unit action, the env's ``cfg.action_scale``) into the ee's move."""
    o = obs["observation"]
    ee, cube, goal = o[..., :3], o[..., 6:9], obs["desired_goal"]
    u, perp, dist, along, lat = _goal_line(ee, cube, goal)
    pre = cube[..., :2] - STANDOFF * u
    aligned = (jnp.abs(lat) < LAT_TOL) & (along < -0.025)
    low = ee[..., 2:3] < Z_LOW + 0.01
    over_pre = jnp.linalg.norm(ee[..., :2] - pre, axis=-1, keepdims=True) < 0.01

    def at(xy, z):
        return jnp.concatenate([xy, jnp.broadcast_to(z, xy.shape[:-1] + (1,))], -1)

    push = at(ee[..., :2] + u * jnp.minimum(dist + 0.02, push_step) - 0.5 * lat * perp, Z_LOW)
    descend = at(pre, Z_LOW)
    lift = at(ee[..., :2], Z_HIGH)
    go_pre = at(pre, Z_HIGH)
    high = ee[..., 2:3] > Z_HIGH - 0.01
    target = jnp.where(
        aligned & low,
        push,
        jnp.where(over_pre, descend, jnp.where(high, go_pre, lift)),
    )
    move = target - ee
    norm = jnp.linalg.norm(move, axis=-1, keepdims=True)
    move = move * jnp.minimum(1.0, push_step / jnp.maximum(norm, 1e-9))
    return jnp.clip(move / action_scale, -1.0, 1.0)
