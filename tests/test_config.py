"""Settings (agents/config.py, agents/host/settings.py): every bad value and unknown key is refused
in one line naming the key, the value and what is allowed (the nearest keys for a misspelling),
from a dict, from the command line and by train.py (exit code 2, before anything is written)."""

import dataclasses
import os

import pytest
from conftest import POINT_ENV, POINT_TRAIN, train_py

from agents.config import AgentConfig, build, readers
from agents.errors import UsageError
from agents.host.settings import compose, compose_config, from_hydra
from mjx_push import EnvConfig

BASE = {
    "env": dict(POINT_ENV),
    "agent": {"algo": "sac"},
    "train": dict(POINT_TRAIN),
}

# (override, key named, value shown, what is allowed)
BAD = [
    ({"train": {"matmul_precision": "fp8"}}, "train.matmul_precision", "'fp8'", "choose one of"),
    ({"train": {"update_unroll": 0}}, "train.update_unroll", "0", "integer >= 1"),
    ({"train": {"batch_size": -1}}, "train.batch_size", "-1", "integer >= 1"),
    ({"train": {"batch_size": 1.5}}, "train.batch_size", "1.5", "integer >= 1"),
    ({"train": {"num_envs": 0}}, "train.num_envs", "0", "integer >= 1"),
    ({"train": {"num_seeds": 0}}, "train.num_seeds", "0", "integer >= 1"),
    ({"train": {"total_env_steps": 0}}, "train.total_env_steps", "0", "integer >= 1"),
    ({"train": {"buffer_size": "big"}}, "train.buffer_size", "'big'", "integer >= 1"),
    ({"train": {"learning_starts": -5}}, "train.learning_starts", "-5", "integer >= 0"),
    ({"train": {"eval_every": 0}}, "train.eval_every", "0", "integer >= 1"),
    ({"train": {"eval_every": 4}}, "train.eval_every", "4", ">= train.num_envs (8)"),
    ({"train": {"eval_episodes": 0}}, "train.eval_episodes", "0", "integer >= 1"),
    ({"train": {"n_sampled_goal": -1}}, "train.n_sampled_goal", "-1", "integer >= 0"),
    ({"train": {"her_strategy": "later"}}, "train.her_strategy", "'later'", "choose one of"),
    ({"train": {"updates_per_env_step": 0}}, "train.updates_per_env_step", "0", "number > 0"),
    ({"train": {"updates_per_env_step": float("nan")}}, "train.updates_per_env_step", "nan", "finite number > 0"),
    ({"train": {"updates_per_env_step": 0.3}}, "train.updates_per_env_step", "0.3", "whole number"),
    ({"train": {"stop_at_success": 1.5}}, "train.stop_at_success", "1.5", "in (0, 1] or null"),
    ({"train": {"buffer_size": 100, "batch_size": 512}}, "train.buffer_size", "100", ">= train.batch_size (512)"),
    ({"train": {"buffer_size": 200, "batch_size": 16}}, "train.buffer_size", "200", "2 episodes per env slot"),
    ({"agent": {"algo": "ppo"}}, "agent.algo", "'ppo'", "choose one of"),
    ({"agent": {"gamma": 1.5}}, "agent.gamma", "1.5", "in [0, 1]"),
    ({"agent": {"tau": 0.0}}, "agent.tau", "0.0", "in (0, 1]"),
    ({"agent": {"actor_lr": -1e-3}}, "agent.actor_lr", "-0.001", "finite number > 0"),
    ({"agent": {"critic_lr": float("inf")}}, "agent.critic_lr", "inf", "finite number > 0"),
    ({"agent": {"hidden_sizes": []}}, "agent.hidden_sizes", "[]", "non-empty list"),
    ({"agent": {"normalize_obs": "yes"}}, "agent.normalize_obs", "'yes'", "true or false"),
    ({"agent": {"algo": "tqc", "top_quantiles_to_drop": 25}}, "agent.top_quantiles_to_drop", "25", "[0, 24]"),
    ({"agent": {"log_std_max": -30.0}}, "agent.log_std_max", "-30.0", "> log_std_min"),
    ({"env": {"reward_type": "shaped"}}, "env.reward_type", "'shaped'", "choose one of"),
    ({"env": {"task": "reach"}}, "env.task", "'reach'", "choose one of"),
    ({"env": {"distance_threshold": float("inf")}}, "env.distance_threshold", "inf", "finite number"),
    ({"env": {"episode_length": True}}, "env.episode_length", "True", "an integer"),
    ({"env": {"action_scale": -0.1}}, "env.action_scale", "-0.1", "> 0"),
    ({"checkpoint": {"keep": 0}}, "checkpoint.keep", "0", "integer >= 1"),
    ({"checkpoint": {"every_chunks": -1}}, "checkpoint.every_chunks", "-1", "integer >= 0"),
    ({"checkpoint": {"save_buffer": "yes"}}, "checkpoint.save_buffer", "'yes'", "true or false"),
    ({"wandb": {"mode": "cloud"}}, "wandb.mode", "'cloud'", "choose one of"),
    ({"seed": -1}, "seed", "-1", "integer in [0, "),
    ({"seed": 2**32}, "seed", str(2**32), "[0, "),
    ({"sweep": [1, 2]}, "sweep", "[1, 2]", "a mapping of sweep.* keys"),
]


def _with(override):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for section, vals in override.items():
        d[section] = {**d.get(section, {}), **vals} if isinstance(vals, dict) else vals
    return d


@pytest.mark.parametrize("override, key, shown, allowed", BAD, ids=[f"{b[1]}={b[2]}" for b in BAD])
def test_bad_config_names_key_value_and_what_is_allowed(override, key, shown, allowed):
    with pytest.raises(ValueError) as e:
        build(_with(override))
    msg = str(e.value)
    assert f"{key}={shown} is not allowed" in msg, msg
    assert allowed in msg, msg


@pytest.mark.parametrize(
    "override, message",
    [
        ({"train": {"bogus": 1}}, "train.bogus is not a setting (the train.* keys are ["),
        ({"train": {"num_env": 4}}, "train.num_env is not a setting; did you mean train.num_envs"),
        ({"agent": {"wings": 2}}, "agent.wings is not a setting (the agent.* keys are ["),
        ({"sede": 3}, "sede is not a setting; did you mean seed"),
        ({"agent": {"n_quantiles": 10}}, "agent.n_quantiles is read only by algo=tqc, not by algo=sac"),
    ],
)
def test_unknown_or_unread_key_names_the_nearest_or_its_readers(override, message):
    with pytest.raises(ValueError) as e:
        build(_with(override))
    assert message in str(e.value), str(e.value)


def test_base_config_is_valid_and_values_are_typed_as_declared():
    cfg = build(
        {
            **BASE,
            "train": {**BASE["train"], "buffer_size": 1e6},
            "agent": {"algo": "sac", "gamma": 1, "hidden_sizes": [4, 4]},
        }
    )
    assert cfg.train.buffer_size == 1_000_000 and isinstance(cfg.train.buffer_size, int)  # YAML's 1e6 is a float
    assert cfg.agent.gamma == 1.0 and isinstance(cfg.agent.gamma, float) and cfg.agent.hidden_sizes == (4, 4)
    with pytest.raises(ValueError, match=r"agent\.hidden_sizes=\[4, 0\] is not allowed"):  # as the user wrote it
        AgentConfig(hidden_sizes=[4, 0])


@pytest.mark.parametrize(
    "args,message",
    [
        (["train.num_env=4"], "train.num_env is not a setting; did you mean train.num_envs"),
        (["agent.actorlr=1"], "did you mean agent.actor_lr"),
        (["agent.n_quantiles=10"], "agent.n_quantiles is read only by algo=tqc, not by algo=sac"),
        (["algo=ppo"], "algo='ppo' is not allowed; choose one of ['ddpg', 'sac', 'tqc']"),
        (["env=foo"], "env='foo' is not allowed; choose one of ['pick_and_place', 'point', 'push', 'slide']"),
        (["seeds=3"], "seeds is not a setting; did you mean seed"),
        (["train.batch_size=abc"], "train.batch_size='abc' is not allowed; it must be an integer >= 1"),
        (["train.batch_size=1.5"], "train.batch_size=1.5 is not allowed; it must be an integer >= 1"),
        (["env.timestep=fast"], "env.timestep='fast' is not allowed; it must be a finite number"),
        (
            ["agent.hidden_sizes=256,256"],
            "agent.hidden_sizes=256,256'; 1. To use it as a list, use key=[value1,value2]",
        ),
    ],
)
def test_a_bad_command_line_is_one_line(args, message):
    with pytest.raises(UsageError) as e:
        compose_config(args)
    assert message in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_command_lines_compose_with_integral_floats_as_integers():
    cfg = compose_config(
        [
            "train.buffer_size=1e6",
            "train.total_env_steps=2.5e5",
            "env.n_substeps=2e1",
            "agent.actor_lr=1e-3",
            "seed=3",
            "preset=gpu_fast",
        ]
    )
    assert (cfg.train.buffer_size, cfg.train.total_env_steps, cfg.env.n_substeps) == (1_000_000, 250_000, 20)
    assert cfg.agent.actor_lr == 1e-3 and cfg.seed == 3 and cfg.train.num_envs == 1024
    cfg = compose_config(["algo=tqc", "agent.n_quantiles=10", "train.num_envs=8"])
    assert cfg.agent.n_quantiles == 10 and cfg.train.num_envs == 8


@pytest.mark.parametrize("algo", ["ddpg", "sac", "tqc"])
def test_every_setting_is_a_key_with_its_declared_default_and_unread_ones_are_refused(algo):
    """configs/ composes onto the defaults of agents/config.py, so every field (the env's physics
    included) can be overridden without Hydra's `+` and has its declared default unless a group file
    overrides it; a value other than its default for an agent key the algorithm does not read is refused."""
    cfg = compose([f"algo={algo}", "agent.max_grad_norm=1.0", "env.n_substeps=5"])
    assert set(cfg.agent) == {f.name for f in dataclasses.fields(AgentConfig)}
    assert set(cfg.env) == {f.name for f in dataclasses.fields(EnvConfig)}
    for f in dataclasses.fields(AgentConfig):
        if f.name not in ("algo", "max_grad_norm"):
            assert cfg.agent[f.name] == (list(f.default) if isinstance(f.default, tuple) else f.default), f.name
    built = from_hydra(cfg)
    assert built.agent.max_grad_norm == 1.0 and built.env.n_substeps == 5 and built.agent.algo == algo
    unread = [f for f in dataclasses.fields(AgentConfig) if algo not in readers(f)]
    for f in unread:
        with pytest.raises(UsageError, match=f"agent.{f.name} is read only by algo="):
            compose_config([f"algo={algo}", f"agent.{f.name}={1 if f.default is None else f.default + 1}"])
    assert len(unread) == {"ddpg": 9, "sac": 3, "tqc": 0}[algo]


@pytest.mark.parametrize(
    "args, shown",
    [
        (["train.buffer_size=100", "train.batch_size=512"], "train.buffer_size=100 is not allowed"),
        (["agent.gamma=1.5"], "agent.gamma=1.5 is not allowed"),
        (["train.num_env=4"], "did you mean train.num_envs"),
        (["algo=foo"], "algo='foo' is not allowed; choose one of ['ddpg', 'sac', 'tqc']"),  # Hydra's OSError
        (
            ["-m", "algo=tqc,ddpg", "agent.alpha_lr=0.1"],
            "agent.alpha_lr is read only by algo=sac|tqc, not by algo=ddpg",
        ),
    ],
)
def test_train_py_refuses_a_bad_config_before_anything_starts(args, shown, tmp_path):
    """exit code 2 and one line, before JAX starts and before Hydra makes a directory for any job (a
    multirun's jobs are all checked first)."""
    p = train_py(*args, "env=point", f"out_dir={tmp_path}", timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stderr.startswith("config error: ") and shown in p.stderr and p.stderr.count("\n") == 1, p.stderr
    assert "compil" not in p.stdout and os.listdir(tmp_path) == []


def test_train_py_prints_the_composed_config():
    p = train_py("--cfg", "job", "env=slide", "agent.max_grad_norm=1", timeout=120)
    assert p.returncode == 0, p.stderr
    assert "task: slide" in p.stdout and "max_grad_norm: 1" in p.stdout and "n_quantiles: 25" in p.stdout


def test_a_multiruns_jobs_are_the_product_of_its_sweeps_in_hydras_order():
    from agents.host.settings import sweep_jobs

    jobs = sweep_jobs(["algo=ddpg,sac", "env=point", "seed=range(0,3)", "train.num_envs=4"])
    assert jobs == [
        [f"algo={a}", "env=point", f"seed={s}", "train.num_envs=4"] for a in ("ddpg", "sac") for s in (0, 1, 2)
    ]
    assert sweep_jobs(["agent.hidden_sizes=[8,8]"]) == [["agent.hidden_sizes=[8,8]"]]  # a list is one value
    assert sweep_jobs(["algo=choice(tqc,ddpg)", "seed=3"]) == [["algo=tqc", "seed=3"], ["algo=ddpg", "seed=3"]]


def test_explicit_keys_are_the_command_lines_own():
    """Only keys set on the command line itself count as explicit (a resume trains a run on only by those), not
    the keys a group choice's file sets."""
    from agents.host.settings import explicit_keys, named_keys

    overrides = ["preset=cpu", "train.total_env_steps=5", "+x.y=1", "algo=sac"]
    assert explicit_keys(overrides) == {"train.total_env_steps", "x.y"}
    assert "train.total_env_steps" in named_keys(["preset=cpu"]) and not explicit_keys(["preset=cpu"])
