"""Any mjx_push env as a ``brax.envs.base.Env``, and its names in Brax's registry. Importing this module
registers them and gives ``jax`` back ``device_put_replicated`` for Brax's trainers (docs/INTEROP.md, "Brax")."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import mjx_push.physics.quiet  # noqa: F401  (mujoco.mjx imported quietly, before brax imports it)

# isort: split
from brax import envs as _brax_envs
from brax.envs.base import Env, State

import mjx_push
from mjx_push.interop.registration import env_config
from mjx_push.tasks import DEFAULT, TASKS

# Brax registry name -> EnvConfig.task
BRAX_NAMES = {t.brax_name: t.name for t in TASKS.values()}


def _device_put_replicated(x, devices):
    """``x`` stacked once per device on a new leading axis (pmap's input). On one device no mesh of our own:
    it would clash with the one pmap makes (axis ``i``) where the two meet in one program."""
    if len(devices) == 1:
        return jax.tree.map(lambda a: jax.device_put(jnp.asarray(a)[None], devices[0]), x)
    sharding = jax.sharding.NamedSharding(jax.sharding.Mesh(np.array(devices), ("i",)), jax.sharding.PartitionSpec("i"))
    return jax.tree.map(lambda a: jax.device_put(jnp.stack([jnp.asarray(a)] * len(devices)), sharding), x)


def restore_device_put_replicated() -> None:
    """Give ``jax`` back ``device_put_replicated`` (removed in JAX 0.10, still called by Brax's trainers)."""
    try:
        jax.device_put_replicated  # noqa: B018
    except AttributeError:
        jax.device_put_replicated = _device_put_replicated


class BraxPushEnv(Env):
    """A single-instance mjx_push env; obs = concat(observation, desired_goal), the task's EnvState as
    ``pipeline_state``, ``done`` = terminated; ``info`` holds the reached state's achieved and desired goals."""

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
            info={
                **{k: v.astype(jnp.float32) for k, v in s.info.items()},
                "achieved_goal": s.obs["achieved_goal"],
                "desired_goal": s.obs["desired_goal"],
            },
        )

    def reset(self, rng: jax.Array) -> State:
        return self._wrap(self.task_env.reset(rng))

    def step(self, state: State, action: jax.Array) -> State:
        s = self.task_env.step(state.pipeline_state, action)
        out = self._wrap(s)
        # keep the keys Brax's wrappers added (steps, truncation, first_obs, ...)
        return state.replace(
            pipeline_state=s,
            obs=out.obs,
            reward=out.reward,
            done=out.done,
            metrics={**state.metrics, **out.metrics},
            info={**state.info, **out.info},
        )

    @property
    def observation_size(self) -> int:
        return self.task_env.observation_size + self.task_env.goal_size

    @property
    def action_size(self) -> int:
        return self.task_env.action_size

    @property
    def backend(self) -> str:
        return "mjx"


def make_brax_env(task: str = DEFAULT, **env_cfg) -> BraxPushEnv:
    """``BraxPushEnv(make_env(EnvConfig(task=task, **env_cfg)))``; an unknown setting: ValueError, the nearest."""
    return BraxPushEnv(mjx_push.make_env(env_config(task=task, **env_cfg)))


def register_brax_envs() -> None:
    """Put every name of ``BRAX_NAMES`` in Brax's registry (``brax.envs.get_environment(name, **env_cfg)``)."""
    for name, task in BRAX_NAMES.items():
        _brax_envs.register_environment(name, lambda task=task, **kw: make_brax_env(task, **kw))


register_brax_envs()
restore_device_put_replicated()

__all__ = ["BRAX_NAMES", "BraxPushEnv", "make_brax_env", "register_brax_envs", "restore_device_put_replicated"]
