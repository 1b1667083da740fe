"""Faults a run stops cleanly on or survives (docs/RELIABILITY.md): memory that does not fit, and
non-finite states, actions, losses and parameters. The 2-D point task with tiny networks."""

import math
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import all_finite, checkpoint_steps, jit_quick, restore_step, tiny_point_cfg, unfinished_checkpoints

from agents.algos import make_agent
from agents.host.memory import MemoryBudgetError, check_fits, estimate_bytes
from agents.host.program import build_program
from agents.host.rundir.checkpoint import Checkpointer
from agents.host.runner import run
from agents.replay import buffer as rb
from agents.training.loop import chunk_steps, make_train, param_health
from mjx_push import make_env

# --------------------------------------------------------------------------- memory


def test_buffer_estimate_equals_allocated_bytes():
    cfg = tiny_point_cfg(train={"num_seeds": 2})
    trainer = build_program(cfg).trainer
    est = estimate_bytes(cfg, trainer.venv, trainer.spec)
    env = make_env(cfg.env)
    buf = rb.init(
        cfg.train.buffer_size,
        cfg.train.num_envs,
        env.episode_length,
        env.observation_size,
        env.goal_size,
        env.action_size,
    )
    assert est["buffer"] == sum(x.nbytes for x in jax.tree.leaves(buf))
    ts = jit_quick(trainer.init)(jax.random.PRNGKey(0))
    assert est["agent_state"] == sum(x.nbytes for x in jax.tree.leaves(ts.agent))
    assert est["env_state"] == sum(
        x.nbytes for x in jax.tree.leaves(jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 4)))
    )
    assert est["total"] == 2 * est["per_seed"] and est["per_seed"] > est["buffer"] + est["agent_state"]


def test_absurd_buffer_fails_before_allocating(tmp_path, monkeypatch):
    import agents.host.memory as memory
    import agents.host.program as program

    # a fixed device size, so the suggestion and the re-check see the same budget (MemAvailable moves)
    monkeypatch.setattr(memory, "device_memory_bytes", lambda: 8 << 30)
    cfg = tiny_point_cfg(train={"buffer_size": 10**12})  # 10**12 transitions: ~0.2 TB for the point task
    inits = []
    real_seed_keys = program.seed_keys
    monkeypatch.setattr(program, "seed_keys", lambda *a: inits.append(a) or real_seed_keys(*a))  # feeds init
    with pytest.raises(MemoryError) as e:
        run(cfg, str(tmp_path / "r"))
    assert isinstance(e.value, ValueError)  # a config error, like every other one
    msg = str(e.value)
    assert "train.buffer_size=1000000000000 is too large" in msg, msg
    assert not inits and not os.path.exists(tmp_path / "r")  # nothing initialised, nothing written
    # the suggested value fits the same device
    suggested = int(msg.split("train.buffer_size=")[2].split()[0])
    assert suggested >= 2 * 4 * 20 and suggested % (4 * 20) == 0
    small = tiny_point_cfg(train={"buffer_size": suggested})
    trainer = build_program(small).trainer
    est = check_fits(small, trainer.venv, trainer.spec)
    assert est["total"] <= est["budget"]


def test_too_many_seeds_names_num_seeds_and_a_count_that_fits():
    cfg = tiny_point_cfg(train={"num_seeds": 64, "buffer_size": 40_000})
    trainer = build_program(cfg).trainer
    est = estimate_bytes(cfg, trainer.venv, trainer.spec)
    limit = int(est["per_seed"] * 10 / 0.8)  # room for 10 seeds
    with pytest.raises(MemoryBudgetError, match=r"train\.num_seeds=10 fits") as e:
        check_fits(cfg, trainer.venv, trainer.spec, limit_bytes=limit)
    assert "train.buffer_size=" in str(e.value)
    check_fits(
        tiny_point_cfg(train={"num_seeds": 10, "buffer_size": 40_000}), trainer.venv, trainer.spec, limit_bytes=limit
    )


# --------------------------------------------------------------------------- numerical faults


@pytest.fixture(scope="module")
def point_loop():
    cfg = tiny_point_cfg()
    env, agent = make_env(cfg.env), make_agent(cfg.agent)
    trainer = make_train(cfg.train, env, agent)
    ts = jit_quick(trainer.prefill)(jit_quick(trainer.init)(jax.random.PRNGKey(1)))
    chunk = jit_quick(lambda ts: trainer.train_chunk(ts, jax.random.PRNGKey(2), 0)[:2])
    return cfg, trainer, chunk, ts


def test_nonfinite_state_ends_only_that_slot_point(point_loop):
    cfg, trainer, chunk, ts = point_loop
    venv = trainer.venv
    step = jit_quick(venv.step)
    action = jnp.full((4, 2), 0.1, jnp.float32)
    bad_env = ts.env.replace(data=ts.env.data.at[2].set(jnp.nan))
    clean, out = step(ts.env, action), step(bad_env, action)
    assert np.asarray(out.info["nonfinite"]).tolist() == [False, False, True, False]
    assert bool(out.terminated[2]) and int(out.step[2]) == 0  # slot 2 restarted
    assert all_finite(out.obs) and all_finite(out.info["final_obs"]) and all_finite(out.data)
    for i in (0, 1, 3):  # the other slots went on exactly as without the fault
        for a, b in zip(jax.tree.leaves(clean), jax.tree.leaves(out)):
            np.testing.assert_array_equal(np.asarray(a)[i], np.asarray(b)[i])
    # in the compiled loop: counted once, the chunk stays finite, the fault is flagged in the buffer
    ts2, m = chunk(jax.tree.map(jnp.copy, ts.replace(env=bad_env)))
    assert float(m["nonfinite_episodes"]) == 1.0
    assert all_finite(dict(m)) and float(m["nonfinite_params"]) == 0.0
    assert all_finite(ts2.buffer.obs) and all_finite(ts2.env)
    assert int(jnp.sum(ts2.buffer.fault)) == 1


def test_param_health_counts_nonfinite_leaves(point_loop):
    _, _, _, ts = point_loop
    ok = param_health(ts.agent)
    assert float(ok["nonfinite_params"]) == 0 and math.isfinite(float(ok["param_norm"]))
    leaves, tdef = jax.tree.flatten(ts.agent.critic_opt_state)  # an Adam moment: not in param_norm
    i = next(j for j, x in enumerate(leaves) if jnp.issubdtype(x.dtype, jnp.floating) and x.size)
    leaves[i] = leaves[i].at[(0,) * leaves[i].ndim].set(jnp.nan)
    h = param_health(ts.agent.replace(critic_opt_state=jax.tree.unflatten(tdef, leaves)))
    assert float(h["nonfinite_params"]) == 1.0 and math.isfinite(float(h["param_norm"]))
    h = param_health(ts.agent.replace(actor_params=jax.tree.map(lambda x: x * jnp.nan, ts.agent.actor_params)))
    assert float(h["nonfinite_params"]) > 0 and math.isnan(float(h["param_norm"]))


def test_nan_actions_never_reach_the_simulator(point_loop):
    cfg, trainer, chunk, ts = point_loop
    env = trainer.venv.env
    s = env.reset(jax.random.PRNGKey(0))
    for a, same_as in [([jnp.nan, 0.5], [0.0, 0.5]), ([jnp.inf, -jnp.inf], [0.0, 0.0]), ([3.0, -7.0], [1.0, -1.0])]:
        out, ref = env.step(s, jnp.array(a)), env.step(s, jnp.array(same_as))
        np.testing.assert_array_equal(np.asarray(out.data), np.asarray(ref.data))
        assert float(out.metrics["nonfinite_action"]) == float(not np.all(np.isfinite(a)))
    # a policy whose parameters went NaN: every action is NaN, the env state stays finite, the chunk
    # reports the NaN actions and parameters (the runner then stops the run)
    nan_actor = jax.tree.map(lambda x: x * jnp.nan, ts.agent.actor_params)
    ts2, m = chunk(jax.tree.map(jnp.copy, ts.replace(agent=ts.agent.replace(actor_params=nan_actor))))
    assert float(m["nonfinite_actions"]) == chunk_steps(cfg.train) * cfg.train.num_envs
    assert float(m["nonfinite_params"]) > 0
    assert all_finite(ts2.env) and all_finite(ts2.buffer.obs)


def test_nonfinite_parameters_stop_the_run_and_keep_the_last_checkpoint(tmp_path, monkeypatch):
    cfg = tiny_point_cfg(checkpoint={"every_chunks": 1, "keep": 5})
    d = str(tmp_path / "r")
    assert run(cfg, d, stop_after_chunks=2)["chunks"] == 2

    import agents.host.runner as runner

    class Poisoned(Checkpointer):
        def restore(self, template, **kw):
            ts, meta = super().restore(template, **kw)
            leaves, tdef = jax.tree.flatten(ts.agent.critic_params)
            leaves[0] = leaves[0].at[(0,) * leaves[0].ndim].set(jnp.nan)
            return ts.replace(agent=ts.agent.replace(critic_params=jax.tree.unflatten(tdef, leaves))), meta

    monkeypatch.setattr(runner, "Checkpointer", Poisoned)
    with pytest.raises(FloatingPointError) as e:
        run(cfg, d, resume=True)
    msg = str(e.value)
    assert "at chunk 3" in msg and "last good checkpoint" in msg and "(chunk 2)" in msg
    assert "nonfinite_params" in msg and "critic_loss" in msg and "of seed(s) [0] of 1 at chunk 3" in msg
    monkeypatch.undo()
    ck_dir = os.path.join(d, "checkpoints")
    assert checkpoint_steps(ck_dir) == [1, 2] and not unfinished_checkpoints(ck_dir)  # chunk 3 was never saved
    state, meta = restore_step(d, cfg, 2)
    assert meta["chunk"] == 2 and all_finite(state)


def test_nonfinite_seeds_names_the_seeds_that_diverged():
    from agents.host.report import nonfinite, nonfinite_seeds

    m = {
        "critic_grad_norm": np.array([1.2, np.inf, 1.3, 1.1]),
        "q_mean": np.array([-1.2, 1e10, -1.2, np.nan]),
        "nonfinite_params": np.array([0.0, 0.0, 3.0, 0.0]),
        "actor_loss": np.array([0.1, 0.2, 0.3, 0.4]),
    }
    bad = nonfinite(m)
    assert bad == ["critic_grad_norm", "q_mean", "nonfinite_params"]
    assert nonfinite_seeds(m, bad) == [1, 2, 3]
    assert nonfinite_seeds(m, ["critic_grad_norm"]) == [1] and nonfinite_seeds(m, []) == []
