"""A trained policy out of a run: the agent state of a run directory's latest checkpoint (``load_agent``), and
the policy files (``export_policy``, ``export_onnx_policy``; ``load_policy``, ``read_policy``)."""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import serialization

from agents.algos import Spec, make_agent
from agents.config import AgentConfig
from agents.errors import UsageError
from agents.host.program import state_template
from agents.host.rundir.checkpoint import Checkpointer
from agents.host.rundir.config import load_run_config

FORMAT = "mjx-push-policy-v1"  # files written before the env config was stored have no "env" entry


def check_seed_index(seed_index: int, num_seeds: int) -> None:
    if not 0 <= seed_index < num_seeds:
        raise UsageError(
            f"--seed-index={seed_index} is not allowed; the run has {num_seeds} seed(s) (0..{num_seeds - 1})"
        )


def restore_agent(run_dir: str, cfg):
    """(agent state (S, ...), env steps (S,) summed over devices) of the latest checkpoint, on the first device."""
    if cfg.train.num_devices == 0:
        raise UsageError(
            "train.num_devices=0 in the run's config.json: the run did not store the device count it "
            "trained with; set it there to that count"
        )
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
    """(Config, agent state (S, ...), env steps (S,)) of the latest checkpoint; ``seed_index`` checked first."""
    cfg = load_run_config(run_dir)
    if seed_index is not None:
        check_seed_index(seed_index, cfg.train.num_seeds)
    return (cfg, *restore_agent(run_dir, cfg))


def checkpoint_policy(run_dir: str, seed_index: int = 0):
    """(EnvConfig, deterministic policy(obs) -> action) of vmapped seed ``seed_index`` of a run."""
    cfg, agent_state, _ = load_agent(run_dir, seed_index)
    agent = make_agent(cfg.agent)
    params = agent.policy_params(jax.tree.map(lambda x: x[seed_index], agent_state))
    return cfg.env, (lambda obs: agent.policy(params, obs))


def deterministic_policy(agent_cfg: AgentConfig, state):
    """``policy(obs (..., obs_size)) -> action (..., A)``: the algorithm's deterministic policy, no PRNG op (ONNX)."""
    agent = make_agent(agent_cfg)
    params = agent.policy_params(state)
    return lambda obs: agent.policy(params, obs)


def pick_seed(agent_state, seed_index: int | None):
    """The agent state of vmapped seed ``seed_index`` (all if None), as numpy leaves."""
    pick = (lambda x: np.asarray(x)[seed_index]) if seed_index is not None else np.asarray
    return agent_state.replace(
        actor_params=jax.tree.map(pick, agent_state.actor_params), normalizer=jax.tree.map(pick, agent_state.normalizer)
    )


def export_policy(agent_state, agent_cfg: AgentConfig, path: str, seed_index: int | None = None, env_cfg=None) -> None:
    """Write the deterministic policy of ``agent_state`` (of seed ``seed_index``) with ``env_cfg``, its task."""
    state = pick_seed(agent_state, seed_index)
    payload = {
        "format": FORMAT,
        "config": json.dumps(dataclasses.asdict(agent_cfg)),
        "spec": json.dumps(list(agent_state.spec)),
        "actor_params": state.actor_params,
        "normalizer": serialization.to_state_dict(state.normalizer),
    }
    if env_cfg is not None:
        payload["env"] = json.dumps(dataclasses.asdict(env_cfg))
    write_atomically(path, serialization.msgpack_serialize(payload))


def export_onnx_policy(
    agent_state, agent_cfg: AgentConfig, path: str, seed_index: int | None = None, env_cfg=None
) -> None:
    """``export_policy``'s policy as an ONNX file (``pip install -e '.[onnx]'``)."""
    from agents.host.policy.onnx import onnx_bytes

    state = pick_seed(agent_state, seed_index)
    meta = {"spec": json.dumps(list(state.spec)), "agent": json.dumps(dataclasses.asdict(agent_cfg))}
    if env_cfg is not None:
        meta["env"] = json.dumps(dataclasses.asdict(env_cfg))
    write_atomically(path, onnx_bytes(deterministic_policy(agent_cfg, state), state.spec.obs_size, meta))


def write_atomically(path: str, data: bytes) -> None:
    """``data`` to ``path`` through a temporary file beside it: a reader never sees half a file."""
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _read_msgpack(path: str) -> dict:
    with open(path, "rb") as f:
        raw = f.read()
    try:
        payload = serialization.msgpack_restore(raw)
    except Exception as e:  # msgpack's errors for a file cut short or of another kind share no base class
        raise UsageError(
            f"{path} is not a readable mjx-push policy file (cut short or of another format: {type(e).__name__}: {e})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        fmt = payload.get("format") if isinstance(payload, dict) else None
        raise UsageError(f"{path} is not an exported mjx-push policy (format {fmt!r})")
    return payload


def _state_from_payload(payload: dict):
    """(AgentConfig, agent state holding the file's actor and normaliser) of a file's payload (the state's
    structure traced from ``agent.init``; its other leaves are shapes only)."""
    cfg = AgentConfig(**json.loads(payload["config"]))
    spec = Spec(*json.loads(payload["spec"]))
    template = jax.eval_shape(lambda key: make_agent(cfg).init(key, spec), jax.random.PRNGKey(0))
    return cfg, template.replace(
        actor_params=jax.tree.map(
            jnp.asarray, serialization.from_state_dict(template.actor_params, payload["actor_params"])
        ),
        normalizer=jax.tree.map(jnp.asarray, serialization.from_state_dict(template.normalizer, payload["normalizer"])),
    )


def _policy_from_payload(payload: dict):
    """(jitted deterministic policy, spec) of a file's payload."""
    cfg, state = _state_from_payload(payload)
    return jax.jit(deterministic_policy(cfg, state)), state.spec


def policy_file_agent(path: str):
    """(AgentConfig, agent state, EnvConfig or None) of a msgpack policy file, for ``export_onnx_policy``."""
    payload = _read_msgpack(path)
    cfg, state = _state_from_payload(payload)
    return cfg, state, stored_env_config(payload)


def load_policy(path: str):
    """(policy, spec): jitted deterministic ``policy(obs (..., obs_size)) -> action (..., A)``, obs as in training."""
    return _policy_from_payload(_read_msgpack(path))


class LoadedPolicy(NamedTuple):
    """A policy file read back: jittable ``policy(obs (N, obs_size)) -> action (N, A)``, its sizes, the EnvConfig
    it was exported with (None in older files) and the file's kind (``msgpack`` | ``onnx``)."""

    policy: Callable
    spec: Spec
    env_cfg: Any
    kind: str


def read_policy(path: str) -> LoadedPolicy:
    """Read a policy file: ONNX (``.onnx``, agents.host.policy.onnx) or msgpack (any other name)."""
    if not os.path.isfile(path):
        raise UsageError(f"--policy={path} is not allowed; it must be a policy file (mjx-push export)")
    if path.lower().endswith(".onnx"):
        from agents.host.policy.onnx import read_onnx

        policy, meta = read_onnx(path)
        env_cfg = stored_env_config(meta)
        return LoadedPolicy(policy, Spec(*json.loads(meta["spec"])), env_cfg, "onnx")
    payload = _read_msgpack(path)
    policy, spec = _policy_from_payload(payload)
    env_cfg = stored_env_config(payload)
    return LoadedPolicy(policy, spec, env_cfg, "msgpack")


def stored_env_config(fields: dict):
    """The EnvConfig a policy file's payload or metadata holds under "env"; None in files written before that."""
    return env_config_from_json(fields["env"]) if "env" in fields else None


def env_config_from_json(text: str):
    from mjx_push import EnvConfig

    return EnvConfig(**json.loads(text))


def check_policy_env(loaded: LoadedPolicy, env_cfg, path: str, env) -> None:
    """UsageError unless the policy in ``path`` fits ``env``: the task it was exported with, the env's sizes."""
    if loaded.env_cfg is not None and loaded.env_cfg.task != env_cfg.task:
        raise UsageError(
            f"{path} is a policy for env.task={loaded.env_cfg.task!r}; the env here is env.task={env_cfg.task!r}"
        )
    want = Spec(env.observation_size + env.goal_size, env.action_size)
    if tuple(loaded.spec) != tuple(want):
        raise UsageError(
            f"{path} is a policy for inputs of {loaded.spec.obs_size} and actions of "
            f"{loaded.spec.action_size}; env.task={env_cfg.task!r} has {want.obs_size} and "
            f"{want.action_size}: it is a policy of another task"
        )


def resolve_policy(path: str, run_dir: str | None = None, backend: str | None = None):
    """(EnvConfig, env, LoadedPolicy) for a policy file, on the run's env config if ``run_dir`` is given, else the
    file's (FrankaPush's default where it has none), on physics engine ``backend`` if given; UsageError for a
    policy of another task."""
    from mjx_push import EnvConfig, make_env

    loaded = read_policy(path)
    if run_dir is not None:
        env_cfg = load_run_config(run_dir).env
    else:
        env_cfg = loaded.env_cfg if loaded.env_cfg is not None else EnvConfig()
    if backend is not None:
        env_cfg = dataclasses.replace(env_cfg, backend=backend)
    env = make_env(env_cfg)
    check_policy_env(loaded, env_cfg, path, env)
    return env_cfg, env, loaded
