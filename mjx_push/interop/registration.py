"""The Gymnasium ids of the Franka tasks (panda_mujoco_gym's names in the ``mjx_push`` namespace), registered
by ``import mjx_push`` without JAX work; their keyword arguments are ``EnvConfig`` fields (docs/INTEROP.md)."""

from __future__ import annotations

import dataclasses

import gymnasium

from fieldcheck import did_you_mean
from mjx_push.config import EnvConfig
from mjx_push.tasks import TASKS

NAMESPACE = "mjx_push"
EPISODE_STEPS = 50  # the report env's max_episode_steps
# EnvConfig.task -> id part: the registry's title without "Franka", for the tasks Gymnasium registers
TASK_NAMES = {t.name: t.title.removeprefix("Franka") for t in TASKS.values() if t.gymnasium}
REWARD_NAMES = {"sparse": "Sparse", "dense": "Dense"}  # EnvConfig.reward_type -> id part


def env_config(**fields) -> EnvConfig:
    """``EnvConfig(**fields)``; a name that is not a field is a ValueError naming the nearest one."""
    names = [f.name for f in dataclasses.fields(EnvConfig)]
    for k in fields:
        if k not in names:
            hint = did_you_mean(k, names, quote=True)
            raise ValueError(
                f"{k}={fields[k]!r} is not an env setting; {hint + ' ' if hint else ''}the settings are {names}"
            )
    return EnvConfig(**fields)


def env_id(task: str, reward_type: str = "sparse") -> str:
    """``mjx_push/Franka<Task><Reward>-v0`` for ``EnvConfig.task`` and ``reward_type``."""
    return f"{NAMESPACE}/Franka{TASK_NAMES[task]}{REWARD_NAMES[reward_type]}-v0"


ENV_IDS = tuple(env_id(t, r) for t in TASK_NAMES for r in REWARD_NAMES)


def register_envs() -> None:
    """Register every id in ``ENV_IDS`` with Gymnasium (ids already there are left as they are)."""
    for task in TASK_NAMES:
        for reward_type in REWARD_NAMES:
            name = env_id(task, reward_type)
            if name in gymnasium.registry:
                continue
            gymnasium.register(
                id=name,
                entry_point="mjx_push.interop.gym_env:MJXGoalEnv",
                vector_entry_point="mjx_push.interop.gym_env:make_vec",
                max_episode_steps=EPISODE_STEPS,
                kwargs={"task": task, "reward_type": reward_type},
            )
