"""Adapter: any mjx_push env as a ``brax.envs.base.Env`` for Brax's own trainers.

The observation is ``concat(observation, desired_goal)``; the task's ``EnvState`` travels as
``pipeline_state`` (so Brax's AutoResetWrapper can select it), ``done`` is the task's own
termination (success, physics fault) and time limits come from Brax's EpisodeWrapper:

    env = brax.envs.wrappers.training.wrap(BraxPushEnv(push_env), episode_length=push_env.episode_length)

Note that Brax's AutoResetWrapper restarts a finished slot at that slot's *first* cube and goal;
``mjx_push.wrappers.VecEnv`` samples a fresh one instead.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_push.quiet_mjx import import_mjx_quietly

import_mjx_quietly()  # brax imports mujoco.mjx
from brax.envs.base import Env, State  # noqa: E402


class BraxPushEnv(Env):
    """Wrap a single-instance mjx_push env (``reset(key)``, ``step(state, action)``)."""

    def __init__(self, env):
        self.task_env = env

    @staticmethod
    def _flat(obs) -> jax.Array:
        return jnp.concatenate([obs["observation"], obs["desired_goal"]], axis=-1)

    def _wrap(self, s) -> State:
        return State(
            pipeline_state=s,
            obs=self._flat(s.obs),
            reward=s.reward,
            done=s.terminated.astype(jnp.float32),
            metrics=dict(s.metrics),
            info={k: v.astype(jnp.float32) for k, v in s.info.items()},
        )

    def reset(self, rng: jax.Array) -> State:
        return self._wrap(self.task_env.reset(rng))

    def step(self, state: State, action: jax.Array) -> State:
        s = self.task_env.step(state.pipeline_state, action)
        out = self._wrap(s)
        # keep the keys Brax's wrappers added (steps, truncation, first_obs, ...)
        return state.replace(pipeline_state=s, obs=out.obs, reward=out.reward, done=out.done,
                             metrics={**state.metrics, **out.metrics}, info={**state.info, **out.info})

    @property
    def observation_size(self) -> int:
        return self.task_env.observation_size + self.task_env.goal_size

    @property
    def action_size(self) -> int:
        return self.task_env.action_size

    @property
    def backend(self) -> str:
        return "mjx"
