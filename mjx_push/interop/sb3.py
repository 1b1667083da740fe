"""The batched MJX env as a Stable-Baselines3 ``VecEnv``, all slots in one jitted call (docs/INTEROP.md)."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from mjx_push.interop.gym_env import MJXVectorEnv


class SB3VecEnv(VecEnv):
    """An ``MJXVectorEnv`` behind SB3's ``VecEnv`` API. ``step_wait``: ``dones`` = terminated | truncated, and
    per slot ``is_success``, ``TimeLimit.truncated`` and, where the episode ended, ``terminal_observation``.
    ``env_method`` and ``get_attr`` reach the vector env (``compute_reward`` for HER), the same for any index."""

    def __init__(self, venv: MJXVectorEnv):
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions = None

    def reset(self):
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rew, term, trunc, info = self.venv.step(self._actions)
        done = term | trunc
        final = info["final_obs"]
        infos = []
        for i in range(self.num_envs):
            d = {"is_success": bool(info["is_success"][i]), "TimeLimit.truncated": bool(trunc[i] and not term[i])}
            if done[i]:
                d["terminal_observation"] = {k: v[i] for k, v in final.items()}
            infos.append(d)
        return obs, rew, done, infos

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self):
        return [self.venv.render()]


def make_sb3_vec_env(
    env_id: str = "mjx_push/FrankaPushSparse-v0", num_envs: int = 1, monitor: bool = True, **env_cfg
) -> VecEnv:
    """``SB3VecEnv`` of ``gymnasium.make_vec(env_id, num_envs, ...)``, in a VecMonitor unless ``monitor`` is off."""
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_cfg)
    out = SB3VecEnv(venv)
    return VecMonitor(out, info_keywords=("is_success",)) if monitor else out


__all__ = ["SB3VecEnv", "make_sb3_vec_env"]
