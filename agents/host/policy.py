"""A trained policy out of a run: the agent state of a run directory's latest checkpoint, and the
policy file format (actor parameters, normalizer statistics, network config).

    cfg, agent_state, env_steps = load_agent(run_dir)    # (S, ...) leaves, on this machine's first device
    export_policy(agent_state, cfg.agent, path, seed_index=0)
    policy, spec = load_policy(path)                     # jitted deterministic policy(obs) -> action
"""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from agents.algos import Spec, make_agent
from agents.config import AgentConfig
from agents.errors import UsageError
from agents.host.checkpoint import Checkpointer
from agents.host.program import state_template
from agents.host.settings import load_run_config

FORMAT = "mjx-push-policy-v1"


def check_seed_index(seed_index: int, num_seeds: int) -> None:
    if not 0 <= seed_index < num_seeds:
        raise UsageError(f"--seed-index={seed_index} is not allowed; the run has {num_seeds} seed(s) (0..{num_seeds - 1})")


def restore_agent(run_dir: str, cfg):
    """(agent state (S, ...), env steps (S,)) of a run's latest checkpoint, read without the replay
    buffer and env states, on this machine's first device whatever devices the run trained on: a
    data-parallel run's replicated parameters are taken from its first device and its env steps
    summed over devices."""
    if cfg.train.num_devices == 0:
        raise UsageError("train.num_devices=0 in the run's config.json: the run did not store the device count it "
                         "trained with; set it there to that count")
    ck = Checkpointer(run_dir, cfg.checkpoint)
    try:
        if ck.latest() is None:
            raise UsageError(f"{run_dir} has no checkpoint under {ck.dir}")
        agent, env_steps = ck.restore_agent(state_template(cfg))
    finally:
        ck.close()
    if cfg.train.num_devices == 1:
        return agent, env_steps
    return jax.tree.map(lambda x: x[0], agent), jnp.sum(env_steps, axis=0)


def load_agent(run_dir: str, seed_index: int | None = None):
    """(Config, agent state with a leading seed axis, env steps per seed) of the latest checkpoint;
    ``seed_index`` is checked against the run's seeds first, before anything is built or read."""
    cfg = load_run_config(run_dir)
    if seed_index is not None:
        check_seed_index(seed_index, cfg.train.num_seeds)
    return (cfg, *restore_agent(run_dir, cfg))


def checkpoint_policy(run_dir: str, seed_index: int = 0):
    """(EnvConfig, deterministic policy(obs) -> action) of vmapped seed ``seed_index`` of a run."""
    cfg, agent_state, _ = load_agent(run_dir, seed_index)
    agent = make_agent(cfg.agent)
    state = jax.tree.map(lambda x: x[seed_index], agent_state)
    key = jax.random.PRNGKey(0)
    return cfg.env, (lambda obs: agent.act(state, obs, key, True))


def export_policy(agent_state, agent_cfg: AgentConfig, path: str, seed_index: int | None = None) -> None:
    """Write the deterministic policy of ``agent_state`` (of seed ``seed_index`` if it has a seed axis)."""
    pick = (lambda x: np.asarray(x)[seed_index]) if seed_index is not None else np.asarray
    payload = {
        "format": FORMAT,
        "config": json.dumps(dataclasses.asdict(agent_cfg)),
        "spec": json.dumps(list(agent_state.spec)),
        "actor_params": jax.tree.map(pick, agent_state.actor_params),
        "normalizer": serialization.to_state_dict(jax.tree.map(pick, agent_state.normalizer)),
    }
    with open(path, "wb") as f:
        f.write(serialization.msgpack_serialize(payload))


def load_policy(path: str):
    """Return (policy, spec): ``policy(obs (..., obs_size)) -> action (..., A)``, jitted, deterministic.

    ``obs`` is [observation, desired_goal] concatenated, as in training.
    """
    with open(path, "rb") as f:
        payload = serialization.msgpack_restore(f.read())
    if payload.get("format") != FORMAT:
        raise UsageError(f"{path} is not an exported mjx-push policy (format {payload.get('format')!r})")
    cfg = AgentConfig(**json.loads(payload["config"]))
    spec = Spec(*json.loads(payload["spec"]))
    agent = make_agent(cfg)
    state = agent.init(jax.random.PRNGKey(0), spec)
    state = state.replace(
        actor_params=serialization.from_state_dict(state.actor_params, payload["actor_params"]),
        normalizer=serialization.from_state_dict(state.normalizer, payload["normalizer"]),
    )
    key = jax.random.PRNGKey(0)
    return jax.jit(lambda obs: agent.act(state, obs, key, True)), spec
