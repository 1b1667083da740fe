"""Per-seed sweeps (agents.config.SweepConfig): validation, traced hyperparameters really used per seed, and a
vmapped HER / no-HER pair in one program that learns / does not learn."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import POINT_ENV, POINT_TRAIN, jit_quick

from agents.algos import Spec, Transition, make_agent
from agents.algos.common import HPARAMS, get_hparams, set_hparams
from agents.config import AgentConfig, sweep_groups, swept
from agents.config import build as build_config
from agents.host.rundir.config import load_run_config
from agents.host.runner import run
from agents.replay import buffer as rb
from agents.replay import her
from mjx_push.goals import GoalTask


def _cfg(algo="sac", num_seeds=2, sweep=None, **train):
    return build_config(
        {
            "env": POINT_ENV,
            "agent": dict(algo=algo, hidden_sizes=[64, 64]),
            "train": {**POINT_TRAIN, "num_seeds": num_seeds, **train},
            "sweep": sweep,
            "tensorboard": False,
        }
    )


@pytest.mark.parametrize(
    "sweep, key",
    [
        ({"critic_lr": [1e-3]}, "sweep.critic_lr"),  # one value for two seeds
        ({"critic_lr": [1e-3, -1.0]}, r"sweep.critic_lr\[1\]=-1.0 is not allowed; it must be a finite number > 0"),
        ({"critic_lr": "1e-3"}, "sweep.critic_lr"),
        ({"tau": [0.05, 1.5]}, r"sweep.tau\[1\]=1.5 is not allowed; it must be a finite number in \(0, 1\]"),
        ({"gamma": [0.95, float("nan")]}, r"sweep.gamma=\[0.95, nan\] is not allowed; it must be a non-empty list of"),
        ({"n_sampled_goal": [4, 1.5]}, r"sweep.n_sampled_goal\[1\]"),
        ({"n_sampled_goal": [4, -1]}, r"sweep.n_sampled_goal\[1\]"),
        ({"alpha_lr": [1e-3, 3e-4]}, r"sweep.alpha_lr is read only by algo=sac\|tqc"),  # algo=ddpg below
        ({"batch_size": [64, 128]}, "sweep.batch_size is not a setting"),  # changes a shape: multirun
        ([1, 2], "sweep"),
    ],
)
def test_bad_sweep_names_the_key(sweep, key):
    with pytest.raises(ValueError, match=key):
        _cfg(algo="ddpg" if "alpha_lr" in sweep else "sac", sweep=sweep)


def test_sweep_of_n_sampled_goal_needs_her():
    with pytest.raises(ValueError, match="train.her_strategy"):
        _cfg(sweep={"n_sampled_goal": [4, 0]}, her_strategy="none")


def test_nulls_are_not_swept_and_config_round_trips(tmp_path):
    cfg = _cfg(sweep={"critic_lr": [3e-4, 1e-3], "tau": None, "n_sampled_goal": [4, 0]})
    assert swept(cfg.sweep) == (("critic_lr", (3e-4, 1e-3)), ("n_sampled_goal", (4.0, 0.0)))
    assert sweep_groups(cfg.sweep, 2) == [
        ("critic_lr=0.0003,n_sampled_goal=4", [0]),
        ("critic_lr=0.001,n_sampled_goal=0", [1]),
    ]
    from agents.config import run_dict
    from agents.host.rundir.config import write_run_config

    write_run_config(cfg, str(tmp_path))
    assert run_dict(load_run_config(str(tmp_path))) == run_dict(cfg)  # as the runner stores and resume reads it


@pytest.mark.parametrize("algo", ["ddpg", "sac", "tqc"])
def test_traced_learning_rate_is_used_per_seed(algo):
    """Three vmapped seeds with the same init and batch: critic_lr 0 leaves the critic unchanged
    while 1e-3 moves it; with tau 0 the target network stays put although its critic moved."""
    cfg = AgentConfig(algo=algo, hidden_sizes=(16,))
    agent, spec = make_agent(cfg), Spec(6, 2)
    state = agent.init(jax.random.PRNGKey(0), spec)
    assert set(get_hparams(state)) == set(HPARAMS[algo])
    states = jax.tree.map(lambda x: jnp.stack([x, x, x]), state)
    states = set_hparams(states, {"critic_lr": jnp.array([1e-3, 0.0, 1e-3]), "tau": jnp.array([0.05, 0.05, 0.0])})
    np.testing.assert_array_equal(get_hparams(states)["critic_lr"], np.float32([1e-3, 0.0, 1e-3]))
    k = jax.random.split(jax.random.PRNGKey(1), 4)
    batch = Transition(
        obs=jax.random.normal(k[0], (32, 6)),
        action=jax.random.uniform(k[1], (32, 2), minval=-1),
        reward=-jnp.ones((32,)),
        next_obs=jax.random.normal(k[2], (32, 6)),
        discount=jnp.ones((32,)),
    )
    new, _ = jit_quick(jax.vmap(agent.update, in_axes=(0, None, None)))(states, batch, k[3])

    def moved(new_tree, old_tree):
        return [
            max(
                float(jnp.max(jnp.abs(a[i] - b[i])))
                for a, b in zip(jax.tree.leaves(new_tree), jax.tree.leaves(old_tree))
            )
            for i in range(3)
        ]

    critic = moved(new.critic_params, states.critic_params)
    assert critic[0] > 1e-5 and critic[1] == 0.0 and critic[2] > 1e-5, critic
    target = moved(new.target_critic_params, states.target_critic_params)
    assert target[0] > 1e-7 and target[2] == 0.0, target  # tau 0.05 of a >1e-5 move vs tau 0


def test_traced_relabel_prob_in_her_sample():
    """The relabel probability may be a traced per-seed scalar: 0 relabels nothing, 1 everything."""
    T, E = 5, 4
    buf = rb.init(E * T, 1, T, 3, 2, 2).replace(length=jnp.full((E,), T, jnp.int32))
    cfg = _cfg().env

    def frac(p):
        _, info = her.sample(buf, jax.random.PRNGKey(0), 256, GoalTask(cfg), "future", p)
        return jnp.mean(info["relabeled"].astype(jnp.float32))

    f = jax.jit(jax.vmap(frac))(jnp.array([0.0, 1.0, 0.8]))
    assert float(f[0]) == 0.0 and float(f[1]) == 1.0 and 0.7 < float(f[2]) < 0.9


def test_her_and_no_her_seeds_in_one_program(tmp_path):
    """sweep.n_sampled_goal=[4, 0]: the HER seed solves the sparse point task, the other does not."""
    cfg = _cfg(num_seeds=2, sweep={"n_sampled_goal": [4, 0]})
    summary = run(cfg, str(tmp_path))
    s = summary["final_eval_success"]
    assert s[0] > 0.9 and s[1] < 0.5, s
    groups = summary["final_eval_success_by_group"]
    assert groups["n_sampled_goal=4"]["seeds"] == [0] and groups["n_sampled_goal=0"]["seeds"] == [1]
    assert summary["sweep"] == {"n_sampled_goal": [4.0, 0.0]}
    by_group = summary["first_reached"]["by_group"]  # thresholds per group, not only over all seeds
    assert "first_50" in by_group["n_sampled_goal=4"] and "first_50" not in by_group["n_sampled_goal=0"], by_group


@pytest.mark.parametrize("algo", ["sac", "tqc"])
def test_sac_tqc_action_noise_is_traced_off_by_default_and_clipped(algo):
    cfg = AgentConfig(algo=algo, hidden_sizes=(16,))
    agent = make_agent(cfg)
    state = agent.init(jax.random.PRNGKey(0), Spec(6, 2))
    assert float(state.hparams["exploration_noise"]) == 0.0  # SAC/TQC default
    assert float(
        make_agent(AgentConfig(algo="ddpg")).init(jax.random.PRNGKey(0), Spec(6, 2)).hparams["exploration_noise"]
    ) == pytest.approx(0.2)  # DDPG default (Table 1)
    obs, key = jax.random.normal(jax.random.PRNGKey(1), (256, 6)), jax.random.PRNGKey(2)
    noisy = state.replace(hparams={**state.hparams, "exploration_noise": jnp.float32(0.5)})
    act = jit_quick(agent.act)
    a0, a1 = act(state, obs, key, False), act(noisy, obs, key, False)
    assert float(jnp.max(jnp.abs(a1))) <= 1.0
    d = np.asarray(a1 - a0)
    assert 0.2 < float(np.std(d)) < 0.5, np.std(d)  # N(0, 0.5^2), shrunk a little by the clip
    np.testing.assert_array_equal(act(state, obs, key, True), act(noisy, obs, key, True))  # eval: no noise
