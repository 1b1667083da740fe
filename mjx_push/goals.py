"""Goal-conditioned reward and success: the one implementation the env and HER both call."""

from __future__ import annotations

import jax.numpy as jnp

from fieldcheck import fail
from mjx_push.config import REWARD_TYPES


def goal_distance(achieved_goal: jnp.ndarray, desired_goal: jnp.ndarray) -> jnp.ndarray:
    """Euclidean distance over the last axis: (..., G), (..., G) -> (...,)."""
    return jnp.linalg.norm(achieved_goal - desired_goal, axis=-1)


def is_success(achieved_goal: jnp.ndarray, desired_goal: jnp.ndarray, cfg) -> jnp.ndarray:
    """True where the goal is reached: distance <= cfg.distance_threshold (report eq. 3)."""
    return goal_distance(achieved_goal, desired_goal) <= cfg.distance_threshold


def compute_reward(achieved_goal: jnp.ndarray, desired_goal: jnp.ndarray, cfg) -> jnp.ndarray:
    """Reward for ``desired_goal`` with the object at ``achieved_goal``, float32 (...,), broadcast over leading
    dims: sparse (report eq. 3) 0 if distance <= threshold else -1; dense (eq. 4) -distance."""
    d = goal_distance(achieved_goal, desired_goal)
    if cfg.reward_type == "sparse":
        return -(d > cfg.distance_threshold).astype(jnp.float32)
    if cfg.reward_type == "dense":
        return -d.astype(jnp.float32)
    fail("env.reward_type", cfg.reward_type, f"choose one of {REWARD_TYPES}")


class GoalTask:
    """The goal contract the learners use (SB3 asks a goal env the same): ``compute_reward`` and ``is_success`` of
    achieved and desired goals (..., G), broadcast over leading dims, and ``terminates_on_success``. Every task here
    has it from its ``cfg``; a goal env of another package trains here with these three members of its own."""

    def __init__(self, cfg):
        self.cfg = cfg

    def compute_reward(self, achieved_goal: jnp.ndarray, desired_goal: jnp.ndarray) -> jnp.ndarray:
        return compute_reward(achieved_goal, desired_goal, self.cfg)

    def is_success(self, achieved_goal: jnp.ndarray, desired_goal: jnp.ndarray) -> jnp.ndarray:
        return is_success(achieved_goal, desired_goal, self.cfg)

    @property
    def terminates_on_success(self) -> bool:
        return bool(self.cfg.terminate_on_success)

    def render_state(self, data):
        """What a frame of this env is drawn from (``mjx_push.render.renderer``): the env's Data as it is (the point
        task's position); a MuJoCo task gives its qpos."""
        return data
