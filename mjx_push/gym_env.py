"""A Gymnasium (>= 1.0) ``VectorEnv`` view of the batched MJX env, numpy at the boundary.

    from mjx_push import xla_flags; xla_flags.configure()   # before any JAX work (CPU)
    from mjx_push.gym_env import MJXVectorEnv
    envs = MJXVectorEnv(num_envs=8)                           # FrankaPush, default EnvConfig
    obs, info = envs.reset(seed=0)                            # obs: dict of (8, ...) float32 arrays
    obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
    envs.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)  # == rew (sparse/dense)

Semantics are those of ``mjx_push.wrappers.VecEnv`` (one jitted ``reset`` and ``step`` for the
whole batch):

* **Autoreset: same step** (``metadata["autoreset_mode"] = AutoresetMode.SAME_STEP``). A slot
  whose episode ended (terminated or truncated) is reset inside the same ``step``: the returned
  ``obs`` is already the new episode's first observation, and the observation the step reached
  is in ``info["final_obs"]``. ``rewards``, ``terminations``, ``truncations`` and
  ``info["is_success"]`` describe the step taken.
* ``info["final_obs"]`` is a dict of batched arrays like ``obs`` (every slot; the pre-reset
  observation), valid where ``info["_final_obs"]`` (= terminated | truncated) is True. This is
  the array form of what Gymnasium's ``SyncVectorEnv`` returns as an object array per slot.
* ``info`` also holds ``is_success`` (bool), ``nonfinite`` (bool: a physics fault ended the
  episode) and ``distance`` (m, object to goal), each ``(num_envs,)``, with ``_<key>`` masks.
* Terminations: success (with ``terminate_on_success``) or a physics fault. Truncations: the
  50-step time limit.
* ``reset(seed=s)`` draws every slot's cube and goal from ``PRNGKey(s)``; a later ``reset()``
  without a seed continues from the last key. Per-slot seed lists are not supported.

``MJXGoalEnv`` is one env behind the Gymnasium ``Env`` API with gymnasium-robotics' goal-env methods
(``compute_reward``, ``compute_terminated``, ``compute_truncated``), what ``gymnasium.make`` of an
``mjx_push/Franka*-v0`` id returns inside its 50-step ``TimeLimit`` (mjx_push.registration);
``make_vec`` is those ids' vector entry point.
"""

from __future__ import annotations

import dataclasses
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
from mjx_push.goals import compute_reward as _compute_reward
from mjx_push.goals import is_success as _is_success
from mjx_push.registration import env_config
from mjx_push.wrappers import VecEnv

_INFO_KEYS = ("is_success", "nonfinite")


class MJXVectorEnv(VectorEnv):
    """``num_envs`` MJX envs (FrankaPush by default) behind the Gymnasium vector API."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        num_envs: int = 1,
        env_cfg: EnvConfig | None = None,
        env=None,
        render_mode: str | None = None,
        compiled=None,
    ):
        """``env``: a built single-instance env (else ``make_env(env_cfg)``). ``compiled``: an
        object with ``env`` (a ``VecEnv`` of ``num_envs`` slots), ``reset`` and ``step`` (jitted)
        to reuse instead of compiling new ones."""
        if compiled is not None:
            env = compiled.env.env
            num_envs = compiled.env.num_envs
        if env is None:
            env = mjx_push.make_env(env_cfg if env_cfg is not None else EnvConfig(task="push"))
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} is not allowed; choose None or 'rgb_array'")
        self.env = env
        self.cfg = env.cfg
        self.vec = VecEnv(env, num_envs)  # validates num_envs
        self.num_envs = num_envs
        self.render_mode = render_mode
        self._reset = compiled.reset if compiled is not None else jax.jit(self.vec.reset)
        self._step = compiled.step if compiled is not None else jax.jit(self.vec.step)
        self._state = None
        self._key = None
        self._renderer = None

        inf = np.float32(np.inf)
        self.single_observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-inf, inf, (env.observation_size,), np.float32),
                "achieved_goal": spaces.Box(-inf, inf, (env.goal_size,), np.float32),
                "desired_goal": spaces.Box(-inf, inf, (env.goal_size,), np.float32),
            }
        )
        self.single_action_space = spaces.Box(-1.0, 1.0, (env.action_size,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    # ------------------------------------------------------------------ helpers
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

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)  # seeds self.np_random (used by action_space.sample via its own seed)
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

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """The env's reward (``mjx_push.goals.compute_reward``), numpy in and out; broadcasts."""
        r = _compute_reward(jnp.asarray(achieved_goal, jnp.float32), jnp.asarray(desired_goal, jnp.float32), self.cfg)
        return np.asarray(r)

    def render(self):
        """``rgb_array``: one tiled (H, W, 3) uint8 image of every slot's current state (push only)."""
        if self.render_mode != "rgb_array":
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        from mjx_push import render as r

        if self._renderer is None:
            self._renderer = r.SceneRenderer(320, 240, self.cfg.distance_threshold)
        qpos = np.asarray(jax.device_get(self._state.data.qpos))
        goals = np.asarray(jax.device_get(self._state.obs["desired_goal"]))
        imgs = np.stack([self._renderer.frame(q, g) for q, g in zip(qpos, goals)])
        return r.tile(imgs, int(np.ceil(np.sqrt(self.num_envs))))

    def close_extras(self, **kwargs):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _check_num_envs(num_envs) -> None:
    if not (isinstance(num_envs, (int, np.integer)) and not isinstance(num_envs, bool) and num_envs >= 1):
        raise ValueError(f"num_envs={num_envs!r} is not allowed; it must be an integer >= 1")


def make_vec(num_envs: int = 1, max_episode_steps: int | None = None, render_mode: str | None = None,
             compiled=None, **env_cfg) -> MJXVectorEnv:
    """``MJXVectorEnv(num_envs, EnvConfig(**env_cfg))``: the vector entry point of the registered ids
    (``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``), whose
    ``max_episode_steps`` becomes the env's ``episode_length``. ``compiled``: as ``MJXVectorEnv``'s."""
    _check_num_envs(num_envs)  # before the env is built
    if max_episode_steps is not None:
        if env_cfg.get("episode_length", max_episode_steps) != max_episode_steps:
            raise ValueError(f"episode_length={env_cfg['episode_length']!r} and max_episode_steps={max_episode_steps!r} "
                             "disagree; give one of them")
        env_cfg["episode_length"] = max_episode_steps
    cfg = env_config(**env_cfg)
    if compiled is not None:
        _check_compiled(compiled.env.cfg, env_cfg)
        if compiled.env.num_envs != num_envs:
            raise ValueError(f"compiled is a VecEnv of {compiled.env.num_envs} slots; asked for {num_envs}")
        return MJXVectorEnv(render_mode=render_mode, compiled=compiled)
    return MJXVectorEnv(int(num_envs), cfg, render_mode=render_mode)


def _check_compiled(built: EnvConfig, given: dict) -> None:
    """ValueError unless the settings ``given`` are those of the env ``compiled`` was built with (the
    built env's config holds resolved values, e.g. a backend for ``auto``, so only given keys are compared)."""
    differ = {k: v for k, v in given.items() if getattr(built, k) != v}
    if differ:
        raise ValueError(f"compiled is an env of {built}; asked for {differ}")


@functools.lru_cache(maxsize=None)
def _compiled_single(cfg: EnvConfig):
    """(env, jitted reset, jitted step) of one env instance, shared by every ``MJXGoalEnv`` of ``cfg``."""
    env = mjx_push.make_env(cfg)
    return _Single(env, jax.jit(env.reset), jax.jit(env.step))


@dataclasses.dataclass(frozen=True)
class _Single:
    env: Any
    reset: Any
    step: Any


class MJXGoalEnv(gym.Env):
    """One MJX env (FrankaPush by default) behind the Gymnasium ``Env`` API, numpy at the boundary.

    observation: a dict of float32 arrays ``observation`` (O,), ``achieved_goal`` (3,), ``desired_goal``
    (3,); action: (A,) in [-1, 1]. ``terminated``: success (with ``terminate_on_success``, the
    report env's rule) or a physics fault (``info["nonfinite"]``); the time limit is Gymnasium's
    ``TimeLimit`` (``gymnasium.make`` adds it, ``max_episode_steps=50``), so ``truncated`` is
    always False here. ``reset(seed=s)`` draws the cube and goal from ``s``; a ``reset()`` without
    a seed continues the env's random stream. The jitted reset and step are compiled once per
    ``EnvConfig`` and process, whatever the number of envs made.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, compiled=None, **env_cfg):
        """``env_cfg``: ``EnvConfig`` fields (default FrankaPush, sparse). ``compiled``: an object with
        ``env`` (a single-instance env), ``reset`` and ``step`` (jitted) to use instead."""
        if "episode_length" in env_cfg:
            raise ValueError("episode_length is not a setting of the single env: its time limit is gymnasium's "
                             "max_episode_steps (gymnasium.make(id, max_episode_steps=N))")
        cfg = env_config(**env_cfg)
        if compiled is not None:
            _check_compiled(compiled.env.cfg, env_cfg)
            cfg = compiled.env.cfg
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} is not allowed; choose None or 'rgb_array'")
        if render_mode is not None and cfg.task != "push":
            raise ValueError(f"render_mode={render_mode!r} needs task='push' (the only task with a scene); got {cfg.task!r}")
        self._fns = compiled if compiled is not None else _compiled_single(cfg)
        self.env = self._fns.env
        self.cfg = self.env.cfg
        self.render_mode = render_mode
        self._state = None
        self._renderer = None
        inf = np.float32(np.inf)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-inf, inf, (self.env.observation_size,), np.float32),
                "achieved_goal": spaces.Box(-inf, inf, (self.env.goal_size,), np.float32),
                "desired_goal": spaces.Box(-inf, inf, (self.env.goal_size,), np.float32),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (self.env.action_size,), np.float32)

    def _host(self, s):
        h = jax.device_get({"obs": s.obs, "reward": s.reward, "terminated": s.terminated,
                            "info": {k: s.info[k] for k in _INFO_KEYS}, "distance": s.metrics["distance"]})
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

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """The env's reward (``mjx_push.goals.compute_reward``), numpy in and out; broadcasts."""
        r = _compute_reward(jnp.asarray(achieved_goal, jnp.float32), jnp.asarray(desired_goal, jnp.float32), self.cfg)
        return np.asarray(r)

    def compute_terminated(self, achieved_goal, desired_goal, info=None):
        """Success ends the episode where ``terminate_on_success`` (a physics fault, ``info["nonfinite"]``,
        ends it too, in ``step``); broadcasts."""
        done = np.asarray(_is_success(jnp.asarray(achieved_goal, jnp.float32), jnp.asarray(desired_goal, jnp.float32), self.cfg))
        return done & self.cfg.terminate_on_success

    def compute_truncated(self, achieved_goal, desired_goal, info=None):
        """Always False: the time limit is the ``TimeLimit`` wrapper's."""
        return np.zeros(np.broadcast_shapes(np.shape(achieved_goal)[:-1], np.shape(desired_goal)[:-1]), bool)

    def render(self):
        """``rgb_array``: one (240, 320, 3) uint8 image of the current state."""
        if self.render_mode != "rgb_array":
            return None
        if self._state is None:
            raise RuntimeError("call reset() before render()")
        from mjx_push import render as r

        if self._renderer is None:
            self._renderer = r.SceneRenderer(320, 240, self.cfg.distance_threshold)
        h = jax.device_get({"qpos": self._state.data.qpos, "goal": self._state.obs["desired_goal"]})
        return self._renderer.frame(np.asarray(h["qpos"]), np.asarray(h["goal"]))

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


__all__ = ["MJXGoalEnv", "MJXVectorEnv", "env_config", "make_vec"]
