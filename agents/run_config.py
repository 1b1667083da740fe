"""The whole run's configuration: composed by Hydra, converted, validated and frozen once."""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Mapping

from agents.her import STRATEGIES as HER_STRATEGIES
from agents.checkpoint import CheckpointConfig, validate_checkpoint_config
from agents.loop import UPDATE_METRICS, LoopConfig
from agents.sweep import Sweep, build_sweep
from agents.types import AgentConfig
from mjx_push.config import EnvConfig

MAX_SEED = 2**32 - 1 - 1_000_003
MATMUL_PRECISIONS = ("default", "bfloat16", "tensorfloat32", "float32")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    env: EnvConfig
    agent: AgentConfig
    train: LoopConfig
    checkpoint: CheckpointConfig = CheckpointConfig()
    seed: int = 0  # base PRNG seed; seed s of num_seeds uses fold_in(PRNGKey(seed), s)
    run_name: str = ""  # label for logs
    sweep: Sweep = ()  # per-seed traced hyperparameters (agents.sweep): ((name, values), ...)


def _fail(key: str, value, allowed: str):
    raise ValueError(f"{key}={value!r} is not allowed; {allowed}")


def _int(key, value, lo):
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        _fail(key, value, f"it must be an integer >= {lo}")


def validate_loop_config(c: LoopConfig, episode_length: int) -> None:
    """Range and cross checks of the loop settings; each error names the key and what is allowed."""
    _int("train.num_envs", c.num_envs, 1)
    _int("train.num_seeds", c.num_seeds, 1)
    _int("train.num_devices", c.num_devices, 0)
    _int("train.total_env_steps", c.total_env_steps, 1)
    _int("train.batch_size", c.batch_size, 1)
    _int("train.buffer_size", c.buffer_size, 1)
    _int("train.learning_starts", c.learning_starts, 0)
    _int("train.eval_every", c.eval_every, 1)
    _int("train.eval_episodes", c.eval_episodes, 1)
    _int("train.n_sampled_goal", c.n_sampled_goal, 1)
    _int("train.update_unroll", c.update_unroll, 1)
    if c.update_metrics not in UPDATE_METRICS:
        _fail("train.update_metrics", c.update_metrics, f"choose one of {UPDATE_METRICS}")
    if not isinstance(c.eval_in_chunk, bool):
        _fail("train.eval_in_chunk", c.eval_in_chunk, "choose true or false")
    if c.eval_in_chunk and c.num_devices != 1:
        _fail("train.eval_in_chunk", c.eval_in_chunk,
              f"it needs train.num_devices=1 (got {c.num_devices}); on several devices the evaluation runs after the chunk")
    if c.matmul_precision not in MATMUL_PRECISIONS:
        _fail("train.matmul_precision", c.matmul_precision, f"choose one of {MATMUL_PRECISIONS}")
    if c.her_strategy not in HER_STRATEGIES:
        _fail("train.her_strategy", c.her_strategy, f"choose one of {HER_STRATEGIES}")
    u = c.updates_per_env_step
    if isinstance(u, bool) or not isinstance(u, (int, float)) or not math.isfinite(u) or u <= 0:
        _fail("train.updates_per_env_step", u, "it must be a finite number > 0")
    per_step = u * c.num_envs
    if abs(per_step - round(per_step)) > 1e-6 or round(per_step) < 1:
        _fail(
            "train.updates_per_env_step",
            u,
            f"updates_per_env_step * num_envs ({per_step:g}) must be a whole number >= 1 "
            f"(gradient steps after each step of the {c.num_envs} envs)",
        )
    if c.eval_every < c.num_envs:
        _fail("train.eval_every", c.eval_every,
              f"it must be >= train.num_envs ({c.num_envs}): a chunk is at least one step of every env")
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
    if not isinstance(values, Mapping):
        raise ValueError(f"{section}={values!r} is not allowed; it must be a mapping of {section}.* keys")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(f"unknown key(s) {', '.join(f'{section}.{k}={values[k]!r}' for k in unknown)} are not "
                         f"allowed; the {section}.* keys are {sorted(names)}")
    return cls(**values)


def _precheck_env(values: Mapping[str, Any]) -> None:
    """Checks EnvConfig's own validation leaves out: inf/NaN numbers, booleans given as integers."""
    for k in ("distance_threshold", "action_scale", "timestep"):
        v = values.get(k)
        if isinstance(v, float) and not math.isfinite(v):
            _fail(f"env.{k}", v, "it must be a finite number > 0")
    for k in ("episode_length", "n_substeps", "solver_iterations", "ls_iterations"):
        if isinstance(values.get(k), bool):
            _fail(f"env.{k}", values[k], "it must be an integer >= 1")


def build_config(d: Mapping[str, Any]) -> RunConfig:
    """Turn a plain dict (from Hydra) into a validated, frozen RunConfig."""
    allowed = {"env", "agent", "train", "checkpoint", "seed", "run_name", "sweep"}
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ValueError(f"unknown top-level key(s) {', '.join(f'{k}={d[k]!r}' for k in unknown)} are not allowed; "
                         f"the top-level keys are {sorted(allowed)}")
    agent = dict(d.get("agent", {}))
    if "hidden_sizes" in agent and agent["hidden_sizes"] is not None:
        agent["hidden_sizes"] = tuple(agent["hidden_sizes"])
    env_values = d.get("env", {})
    if isinstance(env_values, Mapping):
        _precheck_env(env_values)
    env = _build(EnvConfig, "env", env_values)
    agent_cfg = _build(AgentConfig, "agent", agent)
    train = _build(LoopConfig, "train", d.get("train", {}))
    validate_loop_config(train, env.episode_length)
    ckpt = _build(CheckpointConfig, "checkpoint", d.get("checkpoint", {}))
    validate_checkpoint_config(ckpt)
    seed = d.get("seed", 0)
    _int("seed", seed, 0)
    if seed > MAX_SEED:  # jax.random.PRNGKey wraps seeds >= 2**32 (2**32 gives seed 0's key)
        _fail("seed", seed, f"it must be an integer in [0, {MAX_SEED}] (evaluation uses seed + 1000003 < 2**32)")
    run_name = d.get("run_name", "")
    if run_name is not None and not isinstance(run_name, (str, int, float)):
        _fail("run_name", run_name, "it must be a string")
    sweep = d.get("sweep")
    if isinstance(sweep, (list, tuple)) and all(isinstance(x, (list, tuple)) and len(x) == 2 for x in sweep):
        sweep = {k: v for k, v in sweep}  # a frozen sweep, as config.json stores it
    sweep = build_sweep(sweep, agent_cfg, train.num_seeds, train.her_strategy)
    return RunConfig(env=env, agent=agent_cfg, train=train, checkpoint=ckpt, seed=seed,
                     run_name=str(run_name or ""), sweep=sweep)


HOST_KEYS = ("hydra", "preset", "out_dir", "tensorboard", "resume", "wandb", "compile_cache")  # read by train.py, not part of a run


def config_from_hydra(d: Mapping[str, Any]) -> RunConfig:
    """build_config of a composed Hydra config (a plain dict), without the host-only keys."""
    return build_config({k: v for k, v in d.items() if k not in HOST_KEYS})


CONFIG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "configs")


def compose_config(overrides, config_dir: str = CONFIG_DIR) -> RunConfig:
    """The validated config ``train.py <overrides>`` would run, composed by Hydra outside a Hydra app
    (the tools'); a bad value is a UsageError."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from agents.errors import UsageError

    with initialize_config_dir(config_dir=config_dir, version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    try:
        return config_from_hydra(OmegaConf.to_container(cfg, resolve=True))
    except ValueError as e:
        raise UsageError(str(e)) from e


def load_run_config(run_dir: str, key: str = "run_dir") -> RunConfig:
    """The validated config a run directory was started with (its config.json); ``key`` names the
    argument that gave the directory in the error for one that holds no run."""
    import json
    import os

    from agents.errors import UsageError

    path = os.path.join(run_dir, "config.json")
    if not os.path.exists(path):
        raise UsageError(f"{key}={run_dir!r} is not allowed; it must be a run directory holding config.json")
    try:
        with open(path) as f:
            stored = json.load(f)
        missing = [k for k in ("env", "agent", "train") if not isinstance(stored, dict) or k not in stored]
        if missing:
            raise ValueError(f"it is not a run's config (no {', '.join(missing)} section)")
        return build_config(stored)
    except ValueError as e:  # not JSON (a damaged file), not a run's config, or settings this version no longer accepts
        raise UsageError(f"{path}: {e}") from e


def holds_run(run_dir: str) -> bool:
    """Whether a directory already holds a run of this project (the config.json the runner writes)."""
    import os

    return os.path.exists(os.path.join(run_dir, "config.json"))


def config_differences(given: RunConfig, stored: RunConfig, only=None) -> list:
    """'section.key: stored X, given Y' for each setting where two run configs differ (of the
    dotted keys in ``only``, when given). A given train.num_devices=0 ("all local devices")
    matches the count the stored run resolved it to."""

    def flat(d, prefix=""):
        out = {}
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
        return out

    a, b = flat(dataclasses.asdict(given)), flat(dataclasses.asdict(stored))
    if a.get("train.num_devices") == 0:
        a["train.num_devices"] = b.get("train.num_devices")
    keys = sorted(set(a) | set(b)) if only is None else sorted((set(a) | set(b)) & set(only))
    return [f"{k}: stored {b.get(k)!r}, given {a.get(k)!r}" for k in keys if a.get(k) != b.get(k)]


def resolve_devices(c: LoopConfig):
    """The devices a run trains on; raises ValueError naming train.num_devices or the setting
    that cannot be split over them (call before compiling)."""
    import jax

    available = jax.devices()
    n = len(available) if c.num_devices == 0 else c.num_devices
    if n > len(available):
        _fail("train.num_devices", c.num_devices, f"only {len(available)} device(s) are visible: use 0 (all) or 1..{len(available)}")
    if n > 1:
        from agents.parallel import local_config

        local_config(c, n)  # divisibility checks
    return available[:n]
