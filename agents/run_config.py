"""The whole run's configuration: composed by Hydra, converted, validated and frozen once."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from agents.checkpoint import CheckpointConfig, validate_checkpoint_config
from agents.loop import LoopConfig
from agents.types import AgentConfig
from mjx_push.config import EnvConfig

HER_STRATEGIES = ("future", "final", "episode", "none")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    env: EnvConfig
    agent: AgentConfig
    train: LoopConfig
    checkpoint: CheckpointConfig = CheckpointConfig()
    seed: int = 0  # base PRNG seed; seed s of num_seeds uses fold_in(PRNGKey(seed), s)
    run_name: str = ""  # label for logs


def _fail(key: str, value, allowed: str):
    raise ValueError(f"{key}={value!r} is not allowed; {allowed}")


def _int(key, value, lo):
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        _fail(key, value, f"it must be an integer >= {lo}")


def validate_loop_config(c: LoopConfig, episode_length: int) -> None:
    """Range and cross checks of the loop settings; each error names the key and what is allowed."""
    _int("train.num_envs", c.num_envs, 1)
    _int("train.num_seeds", c.num_seeds, 1)
    _int("train.total_env_steps", c.total_env_steps, 1)
    _int("train.batch_size", c.batch_size, 1)
    _int("train.buffer_size", c.buffer_size, 1)
    _int("train.learning_starts", c.learning_starts, 0)
    _int("train.eval_every", c.eval_every, 1)
    _int("train.eval_episodes", c.eval_episodes, 1)
    _int("train.n_sampled_goal", c.n_sampled_goal, 1)
    if c.her_strategy not in HER_STRATEGIES:
        _fail("train.her_strategy", c.her_strategy, f"choose one of {HER_STRATEGIES}")
    u = c.updates_per_env_step
    if isinstance(u, bool) or not isinstance(u, (int, float)) or u <= 0:
        _fail("train.updates_per_env_step", u, "it must be a number > 0")
    per_step = u * c.num_envs
    if abs(per_step - round(per_step)) > 1e-6 or round(per_step) < 1:
        _fail(
            "train.updates_per_env_step",
            u,
            f"updates_per_env_step * num_envs ({per_step:g}) must be a whole number >= 1 "
            f"(gradient steps after each step of the {c.num_envs} envs)",
        )
    if c.buffer_size < c.batch_size:
        _fail("train.buffer_size", c.buffer_size, f"it must be >= train.batch_size ({c.batch_size})")
    need = 2 * c.num_envs * episode_length
    if c.buffer_size < need:
        _fail(
            "train.buffer_size",
            c.buffer_size,
            f"it must hold >= 2 episodes per env slot: >= 2 * num_envs * episode_length = {need}",
        )


def _build(cls, section: str, values: Mapping[str, Any]):
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown key(s) {[f'{section}.{k}' for k in unknown]}; allowed: {sorted(names)}")
    return cls(**values)


def build_config(d: Mapping[str, Any]) -> RunConfig:
    """Turn a plain dict (from Hydra) into a validated, frozen RunConfig."""
    allowed = {"env", "agent", "train", "checkpoint", "seed", "run_name"}
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ValueError(f"unknown top-level key(s) {unknown}; allowed: {sorted(allowed)}")
    agent = dict(d.get("agent", {}))
    if "hidden_sizes" in agent and agent["hidden_sizes"] is not None:
        agent["hidden_sizes"] = tuple(agent["hidden_sizes"])
    env = _build(EnvConfig, "env", d.get("env", {}))
    agent_cfg = _build(AgentConfig, "agent", agent)
    train = _build(LoopConfig, "train", d.get("train", {}))
    validate_loop_config(train, env.episode_length)
    ckpt = _build(CheckpointConfig, "checkpoint", d.get("checkpoint", {}))
    validate_checkpoint_config(ckpt)
    seed = d.get("seed", 0)
    _int("seed", seed, 0)
    return RunConfig(env=env, agent=agent_cfg, train=train, checkpoint=ckpt, seed=seed, run_name=str(d.get("run_name", "") or ""))


HOST_KEYS = ("hydra", "preset", "out_dir", "tensorboard", "resume")  # read by train.py, not part of a run


def config_from_hydra(d: Mapping[str, Any]) -> RunConfig:
    """build_config of a composed Hydra config (a plain dict), without the host-only keys."""
    return build_config({k: v for k, v in d.items() if k not in HOST_KEYS})


def load_run_config(run_dir: str) -> RunConfig:
    """The validated config a run directory was started with (its config.json)."""
    import json
    import os

    path = os.path.join(run_dir, "config.json")
    if not os.path.exists(path):
        raise ValueError(f"resume={run_dir!r} is not allowed; it must be a run directory holding config.json")
    with open(path) as f:
        return build_config(json.load(f))
