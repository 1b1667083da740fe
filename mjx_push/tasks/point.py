"""PointReach: a 2-D point reaching a goal under a sparse reward, FrankaPush's contract in a task CI learns
in seconds. p in [-1, 1]^2, p' = clip(p + action_scale * clip(a, -1, 1), -1, 1); start and goal uniform."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_push.config import EnvConfig
from mjx_push.goals import GoalTask, goal_distance
from mjx_push.types import EnvState


class PointReach(GoalTask):
    observation_size = 2
    goal_size = 2
    action_size = 2

    def __init__(self, cfg: EnvConfig):
        self.cfg = cfg
        self.episode_length = cfg.episode_length

    def _obs(self, pos, goal):
        return {"observation": pos, "achieved_goal": pos, "desired_goal": goal}

    def reset(self, key: jax.Array) -> EnvState:
        key, k_pos, k_goal = jax.random.split(key, 3)
        pos = jax.random.uniform(k_pos, (2,), minval=-1.0, maxval=1.0)
        goal = jax.random.uniform(k_goal, (2,), minval=-1.0, maxval=1.0)
        zero = jnp.zeros((), jnp.float32)
        return EnvState(
            data=pos,
            obs=self._obs(pos, goal),
            reward=zero,
            terminated=jnp.zeros((), bool),
            truncated=jnp.zeros((), bool),
            step=jnp.zeros((), jnp.int32),
            key=key,
            info={"is_success": self.is_success(pos, goal), "nonfinite": jnp.zeros((), bool)},
            metrics={
                "distance": goal_distance(pos, goal),
                "nonfinite": zero,
                "nonfinite_action": zero,
                "physics_overflow": zero,
            },
        )

    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        if action.shape != (self.action_size,):
            raise ValueError(f"action has shape {action.shape}; expected ({self.action_size},)")
        goal = state.obs["desired_goal"]
        # jnp.clip(NaN) is NaN: non-finite entries become 0 (no move)
        bad_action = ~jnp.all(jnp.isfinite(action))
        action = jnp.clip(jnp.where(jnp.isfinite(action), action, 0.0), -1.0, 1.0)
        pos = jnp.clip(state.data + self.cfg.action_scale * action, -1.0, 1.0)
        # a non-finite (corrupted) state ends the episode with a finite observation, as FrankaEnv's guard
        finite = jnp.all(jnp.isfinite(pos))
        nonfinite = ~finite
        pos = jnp.where(finite, pos, jnp.where(jnp.isfinite(state.data), state.data, 0.0))
        success = self.is_success(pos, goal)
        step = state.step + 1
        terminated = nonfinite | (success & self.cfg.terminate_on_success)
        return state.replace(
            data=pos,
            obs=self._obs(pos, goal),
            reward=jnp.where(nonfinite, 0.0, self.compute_reward(pos, goal)).astype(jnp.float32),
            terminated=terminated,
            truncated=(step >= self.episode_length) & ~terminated,
            step=step,
            info={"is_success": success, "nonfinite": nonfinite},
            metrics={
                "distance": goal_distance(pos, goal),
                "nonfinite": nonfinite.astype(jnp.float32),
                "nonfinite_action": bad_action.astype(jnp.float32),
                "physics_overflow": jnp.zeros((), jnp.float32),
            },
        )
