"""Policy export: one small file (actor parameters, normalizer statistics, network config) and a
loader that returns a jitted deterministic ``policy(obs) -> action``.

    python -m agents.export runs/<run dir> --seed-index 0 --out policy.msgpack
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import jax
import numpy as np
from flax import serialization

from agents import make_agent
from agents.errors import UsageError
from agents.types import AgentConfig, Spec

FORMAT = "mjx-push-policy-v1"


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


def main(argv=None):
    from mjx_push import xla_flags

    xla_flags.configure()
    p = argparse.ArgumentParser(description="Export the policy of a run's latest checkpoint.")
    p.add_argument("run_dir")
    p.add_argument("--seed-index", type=int, default=0, help="which vmapped seed to export")
    p.add_argument("--out", default=None, help="output file (default <run dir>/policy_s<i>.msgpack)")
    a = p.parse_args(argv)
    from agents.evaluate import check_seed_index, load_agent

    cfg, agent_state, _ = load_agent(a.run_dir)
    check_seed_index(a.seed_index, cfg.train.num_seeds)
    out = a.out or f"{a.run_dir}/policy_s{a.seed_index}.msgpack"
    export_policy(agent_state, cfg.agent, out, a.seed_index)
    print(f"wrote {out}")


if __name__ == "__main__":
    from agents import cli

    sys.exit(cli.run(main))
