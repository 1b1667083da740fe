"""Gymnasium views of the MJX env, numpy at the boundary: ``MJXVectorEnv`` (batched, ``make_vec``) and
``MJXGoalEnv`` (one env with gymnasium-robotics' goal-env methods); docs/INTEROP.md, "Gymnasium ids"."""

from __future__ import annotations

import collections
import functools
from typing import Any

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import mjx_push
from mjx_push.config import EnvConfig
from mjx_push.interop.registration import env_config
from mjx_push.tasks import check_renders
from mjx_push.wrappers import VecEnv

_INFO_KEYS = ("is_success", "nonfinite")


def goal_spaces(env) -> tuple:
    """(observation space, action space) of one env: the goal dict of float32 boxes, actions in [-1, 1]."""
    inf = np.float32(np.inf)
    observation = spaces.Dict(
        {
            "observation": spaces.Box(-inf, inf, (env.observation_size,), np.float32),
            "achieved_goal": spaces.Box(-inf, inf, (env.goal_size,), np.float32),
            "desired_goal": spaces.Box(-inf, inf, (env.goal_size,), np.float32),
        }
    )
    return observation, spaces.Box(-1.0, 1.0, (env.action_size,), np.float32)


class _GoalEnvMethods:
    """What the single and the vector env share: the env's reward on numpy goals, and the scene renderer."""

    env: Any
    _renderer: Any = None

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The env's reward (its ``compute_reward``), numpy in and out; broadcasts."""
        goals = (jnp.asarray(achieved_goal, jnp.float32), jnp.asarray(desired_goal, jnp.float32))
        return np.asarray(self.env.compute_reward(*goals))

    @staticmethod
    def _check_render_mode(render_mode, task: str) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} is not allowed; choose None or 'rgb_array'")
        if render_mode is not None:
            check_renders(task)

    def _scene_renderer(self):
        from mjx_push import render as r

        if self._renderer is None:
            self._renderer = r.renderer(self.env, 320, 240)
        return self._renderer

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class MJXVectorEnv(_GoalEnvMethods, VectorEnv):
    """``num_envs`` MJX envs (FrankaPush by default) behind the Gymnasium vector API, one jitted step for all.
    Same-step autoreset: a slot whose episode ended (terminated: success or physics fault; truncated: the time
    limit) is reset inside that ``step``: ``obs`` is the new episode's first observation, ``info["final_obs"]``
    (batched like ``obs``, valid where ``info["_final_obs"]``) the one the step reached; rewards, terminations,
    truncations and ``info["is_success"]`` describe the step taken. ``info`` also holds ``nonfinite`` and
    ``distance`` (m), (num_envs,) each, with ``_<key>`` masks. ``reset(seed=s)`` seeds all slots, ``reset()``
    goes on from the last key."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        num_envs: int = 1,
        env_cfg: EnvConfig | None = None,
        env=None,
        render_mode: str | None = None,
        compiled=None,
    ):
        """``env``: a built env (else ``make_env(env_cfg)``); ``compiled``: a ``VecEnv``, its jitted reset, step."""
        if compiled is not None:
            env = compiled.env.env
            num_envs = compiled.env.num_envs
        if env is None:
            env = mjx_push.make_env(env_cfg if env_cfg is not None else EnvConfig())
        self._check_render_mode(render_mode, env.cfg.task)
        self.env = env
        self.cfg = env.cfg
        self.vec = VecEnv(env, num_envs)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self._reset = compiled.reset if compiled is not None else jax.jit(self.vec.reset)
        self._step = compiled.step if compiled is not None else jax.jit(self.vec.step)
        self._state = None
        self._key = None

        self.single_observation_space, self.single_action_space = goal_spaces(env)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    @staticmethod
    def _np_obs(obs) -> dict:
        return {k: np.asarray(v, dtype=np.float32) for k, v in jax.device_get(obs).items()}

    def _infos(self, state, done: np.ndarray | None) -> dict:
        info: dict[str, Any] = {}
        host = jax.device_get({k: state.info[k] for k in _INFO_KEYS})
        for k in _INFO_KEYS:
            info[k] = np.asarray(host[k], dtype=bool)
            info["_" + k] = np.ones(self.num_envs, bool)
        info["distance"] = np.asarray(jax.device_get(state.metrics["distance"]), dtype=np.float32)
        info["_distance"] = np.ones(self.num_envs, bool)
        if done is not None:
            info["final_obs"] = self._np_obs(state.info["final_obs"])
            info["_final_obs"] = done
        return info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            if not isinstance(seed, (int, np.integer)):
                raise ValueError(f"seed={seed!r} is not allowed; pass one integer (all slots draw from it)")
            self._key = jax.random.PRNGKey(int(seed))
        elif self._key is None:
            self._key = jax.random.PRNGKey(int(np.random.SeedSequence().entropy % (2**31)))
        self._key, k = jax.random.split(self._key)
        self._state = self._reset(k)
        return self._np_obs(self._state.obs), self._infos(self._state, None)

    def step(self, actions):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, self.env.action_size):
            raise ValueError(
                f"actions have shape {a.shape}; expected (num_envs, action_size) = "
                f"({self.num_envs}, {self.env.action_size})"
            )
        self._state = self._step(self._state, jnp.asarray(a))
        s = self._state
        host = jax.device_get({"reward": s.reward, "terminated": s.terminated, "truncated": s.truncated})
        term = np.asarray(host["terminated"], dtype=bool)
        trunc = np.asarray(host["truncated"], dtype=bool)
        return (
            self._np_obs(s.obs),
            np.asarray(host["reward"], dtype=np.float32),
            term,
            trunc,
            self._infos(s, term | trunc),
        )

    def render(self):
        """``rgb_array``: one tiled (H, W, 3) uint8 image of every slot's current state."""
        if self.render_mode != "rgb_array":
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        from mjx_push.render import tile

        renderer = self._scene_renderer()
        qpos = np.asarray(jax.device_get(self.env.render_state(self._state.data)))
        goals = np.asarray(jax.device_get(self._state.obs["desired_goal"]))
        imgs = np.stack([renderer.frame(q, g) for q, g in zip(qpos, goals)])
        return tile(imgs, int(np.ceil(np.sqrt(self.num_envs))))

    def close_extras(self, **kwargs):
        self._close_renderer()


def make_vec(
    num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None, compiled=None, **env_cfg
) -> MJXVectorEnv:
    """``MJXVectorEnv(num_envs, EnvConfig(**env_cfg))``, the ids' vector entry (max_episode_steps: episode_length)."""
    if not (isinstance(num_envs, (int, np.integer)) and not isinstance(num_envs, bool) and num_envs >= 1):
        raise ValueError(f"num_envs={num_envs!r} is not allowed; it must be an integer >= 1")  # before the env is built
    if max_episode_steps is not None:
        if env_cfg.get("episode_length", max_episode_steps) != max_episode_steps:
            raise ValueError(
                f"episode_length={env_cfg['episode_length']!r} and max_episode_steps={max_episode_steps!r} "
                "disagree; give one of them"
            )
        env_cfg["episode_length"] = max_episode_steps
    cfg = env_config(**env_cfg)
    if compiled is not None:
        _check_compiled(compiled.env.cfg, env_cfg)
        if compiled.env.num_envs != num_envs:
            raise ValueError(f"compiled is a VecEnv of {compiled.env.num_envs} slots; asked for {num_envs}")
        return MJXVectorEnv(render_mode=render_mode, compiled=compiled)
    return MJXVectorEnv(int(num_envs), cfg, render_mode=render_mode)


def _check_compiled(built: EnvConfig, given: dict) -> None:
    """ValueError unless the ``given`` keys match the built env's config (which holds resolved values)."""
    differ = {k: v for k, v in given.items() if getattr(built, k) != v}
    if differ:
        raise ValueError(f"compiled is an env of {built}; asked for {differ}")


@functools.lru_cache(maxsize=None)
def _compiled_single(cfg: EnvConfig):
    """(env, jitted reset, jitted step) of one env instance, shared by every ``MJXGoalEnv`` of ``cfg``."""
    env = mjx_push.make_env(cfg)
    return _Single(env, jax.jit(env.reset), jax.jit(env.step))


_Single = collections.namedtuple("_Single", "env reset step")  # an env, its jitted reset and step


class MJXGoalEnv(_GoalEnvMethods, gym.Env):
    """One MJX env (FrankaPush by default) behind the Gymnasium ``Env`` API. observation: float32 ``observation``
    (O,), ``achieved_goal`` (3,), ``desired_goal`` (3,); action (A,) in [-1, 1]. ``terminated``: success (with
    ``terminate_on_success``) or a physics fault (``info["nonfinite"]``); ``truncated`` is always False (the time
    limit is ``gymnasium.make``'s ``TimeLimit``). Reset and step are compiled once per ``EnvConfig`` and process."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, compiled=None, **env_cfg):
        """``env_cfg``: ``EnvConfig`` fields; ``compiled``: a single-instance ``env``, its jitted reset and step."""
        if "episode_length" in env_cfg:
            raise ValueError(
                "episode_length is not a setting of the single env: its time limit is gymnasium's "
                "max_episode_steps (gymnasium.make(id, max_episode_steps=N))"
            )
        cfg = env_config(**env_cfg)
        if compiled is not None:
            _check_compiled(compiled.env.cfg, env_cfg)
            cfg = compiled.env.cfg
        self._check_render_mode(render_mode, cfg.task)
        self._fns = compiled if compiled is not None else _compiled_single(cfg)
        self.env = self._fns.env
        self.cfg = self.env.cfg
        self.render_mode = render_mode
        self._state = None
        self.observation_space, self.action_space = goal_spaces(self.env)

    def _host(self, s):
        h = jax.device_get(
            {
                "obs": s.obs,
                "reward": s.reward,
                "terminated": s.terminated,
                "info": {k: s.info[k] for k in _INFO_KEYS},
                "distance": s.metrics["distance"],
            }
        )
        obs = {k: np.asarray(v, dtype=np.float32) for k, v in h["obs"].items()}
        info = {k: bool(h["info"][k]) for k in _INFO_KEYS}
        info["distance"] = float(h["distance"])
        return obs, float(h["reward"]), bool(h["terminated"]), info

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        key = jax.random.PRNGKey(int(self.np_random.integers(0, 2**31 - 1)))
        self._state = self._fns.reset(key)
        obs, _, _, info = self._host(self._state)
        return obs, info

    def step(self, action):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float32)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}; expected (action_size,) = {self.action_space.shape}")
        self._state = self._fns.step(self._state, jnp.asarray(a))
        obs, reward, terminated, info = self._host(self._state)
        return obs, reward, terminated, False, info

    def compute_terminated(self, achieved_goal, desired_goal, info=None):
        """Success, where ``terminate_on_success`` (a physics fault also ends it, in ``step``); broadcasts."""
        goals = (jnp.asarray(achieved_goal, jnp.float32), jnp.asarray(desired_goal, jnp.float32))
        return np.asarray(self.env.is_success(*goals)) & self.env.terminates_on_success

    def compute_truncated(self, achieved_goal, desired_goal, info=None):
        """Always False: the time limit is the ``TimeLimit`` wrapper's."""
        return np.zeros(np.broadcast_shapes(np.shape(achieved_goal)[:-1], np.shape(desired_goal)[:-1]), bool)

    def render(self):
        """``rgb_array``: one (240, 320, 3) uint8 image of the current state."""
        if self.render_mode != "rgb_array":
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        h = jax.device_get({"qpos": self.env.render_state(self._state.data), "goal": self._state.obs["desired_goal"]})
        return self._scene_renderer().frame(np.asarray(h["qpos"]), np.asarray(h["goal"]))

    def close(self):
        self._close_renderer()


__all__ = ["MJXGoalEnv", "MJXVectorEnv", "env_config", "make_vec"]
