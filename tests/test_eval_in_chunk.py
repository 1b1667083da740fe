"""train.eval_in_chunk: the evaluation rides along in the next chunk and gives the same records as the
evaluation after each chunk (on the point task, whose physics does not depend on the batch it is
stepped in), also across a crash and resume."""

import os
import shutil

import jax
import numpy as np
import pytest

from agents import make_agent
from agents.loop import eval_extra_steps, make_train
from agents.plot import read_metrics
from agents.run_config import build_config
from agents.runner import run
from mjx_push import make_env
from mjx_push.wrappers import VecEnv

# 20 vector steps per chunk and 50-step episodes: one ride-along eval step per vector step, one more
# alone after each (q = 1), and a third after the first 10 (r = 10): 20 + 20 + 10 = 50.
CFG = {
    "env": dict(task="point", distance_threshold=0.1, episode_length=50, action_scale=0.15),
    "agent": dict(algo="sac", hidden_sizes=[16]),
    "train": dict(num_envs=2, num_seeds=2, total_env_steps=100 + 3 * 40, batch_size=16, buffer_size=400,
                  learning_starts=80, eval_every=40, eval_episodes=6),
    "checkpoint": dict(every_chunks=1, keep=5),
}


def _cfg(**train):
    return build_config({**CFG, "train": {**CFG["train"], **train}})


@pytest.mark.parametrize("n_chunk,T", [(20, 50), (31, 50), (16, 50), (50, 50), (64, 50), (1, 50), (7, 3)])
def test_the_extra_eval_steps_end_every_episode_inside_the_chunk_and_no_later(n_chunk, T):
    q, r = eval_extra_steps(n_chunk, T)
    assert 0 <= r < n_chunk
    assert n_chunk + q * n_chunk + r == max(T, n_chunk)


def test_step_with_steps_both_batches_as_apart():
    env = make_env(_cfg().env)  # the point task: its physics does not depend on the batch
    vec = VecEnv(env, 2)
    state = vec.reset(jax.random.PRNGKey(0))
    others = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(1), 3))
    a = jax.random.uniform(jax.random.PRNGKey(2), (2, env.action_size), minval=-1, maxval=1)
    b = jax.random.uniform(jax.random.PRNGKey(3), (3, env.action_size), minval=-1, maxval=1)
    step_with, step, raw_step = jax.jit(vec.step_with), jax.jit(vec.step), jax.jit(jax.vmap(env.step))
    for _ in range(env.episode_length + 2):  # past the end of an episode: the slots reset, the others do not
        (state, others), alone, others_alone = step_with(state, a, others, b), step(state, a), raw_step(others, b)
        for x, y in ((state, alone), (others, others_alone)):
            assert jax.tree.structure(x) == jax.tree.structure(y)
            for u, v in zip(jax.tree.leaves(x), jax.tree.leaves(y)):
                np.testing.assert_allclose(u, v, rtol=1e-6, atol=1e-7)
        state, others = alone, others_alone
    assert "final_obs" in state.info and "final_obs" not in others.info
    with pytest.raises(ValueError, match="num_envs, action_size"):
        vec.step_with(state, b, others, b)


def test_train_chunk_eval_is_train_chunk_and_evaluate_of_its_starting_policy():
    cfg = _cfg()
    trainer = make_train(cfg.train, make_env(cfg.env), make_agent(cfg.agent))
    ts = jax.jit(trainer.prefill)(jax.jit(trainer.init)(jax.random.PRNGKey(0)))
    ts, _ = jax.jit(trainer.train_chunk)(ts)  # a policy that is not the initial one
    key = jax.random.PRNGKey(5)
    ts_a, m_a = jax.jit(trainer.train_chunk)(ts)
    ts_b, m_b, ev = jax.jit(trainer.train_chunk_eval)(ts, key)
    for k in m_a:
        np.testing.assert_allclose(m_a[k], m_b[k], rtol=1e-6, err_msg=k)
    for x, y in zip(jax.tree.leaves(ts_a.agent), jax.tree.leaves(ts_b.agent)):
        np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-7)
    start, end = jax.jit(trainer.evaluate)(ts.agent, key), jax.jit(trainer.evaluate)(ts_a.agent, key)
    for k in ev:
        np.testing.assert_allclose(ev[k], start[k], rtol=1e-6, err_msg=k)
    assert float(end["eval_final_distance"]) != float(start["eval_final_distance"])  # not the updated policy


def _records(d):
    return read_metrics(d)  # the finished lines of its metrics.jsonl


def _same_records(ra, rb):
    assert [r["chunk"] for r in ra] == [r["chunk"] for r in rb]
    for x, y in zip(ra, rb):
        assert set(x) == set(y), set(x) ^ set(y)
        for k in ("env_steps", "grad_steps", "eval_success", "eval_final_distance", "critic_loss", "train_success"):
            np.testing.assert_allclose(x[k], y[k], rtol=1e-5, err_msg=f"chunk {x['chunk']} {k}")


def test_runs_log_the_same_records_either_way_also_across_a_crash(tmp_path):
    a, b = str(tmp_path / "after"), str(tmp_path / "in_chunk")
    after = run(_cfg(), a, tensorboard=False)
    in_chunk = run(_cfg(eval_in_chunk=True), b, tensorboard=False)
    assert after["complete"] and in_chunk["complete"] and in_chunk["chunks"] == 3
    _same_records(_records(a), _records(b))
    assert in_chunk["final_eval_success"] == after["final_eval_success"]
    assert in_chunk["first_reached"].keys() == after["first_reached"].keys()

    # A crash after chunk 3, before its checkpoint: in this mode chunk 2's record went out after chunk 3,
    # and checkpoint 2's metadata holds that record without its evaluation; the resumed run drops the
    # logged record 2 (and anything later) and writes it again after chunk 3.
    c = str(tmp_path / "crashed")
    shutil.copytree(b, c)
    shutil.rmtree(os.path.join(c, "checkpoints", "3"))
    os.remove(os.path.join(c, "summary.json"))
    assert [r["chunk"] for r in _records(c)] == [1, 2, 3]
    resumed = run(_cfg(eval_in_chunk=True), c, tensorboard=False, resume=True)
    assert resumed["complete"]
    _same_records(_records(b), _records(c))

    # A stop (SIGTERM, stop_after_chunks) evaluates the last chunk at once: the log is complete to the checkpoint.
    d = str(tmp_path / "stopped")
    part = run(_cfg(eval_in_chunk=True), d, tensorboard=False, stop_after_chunks=2)
    assert part["chunks"] == 2 and [r["chunk"] for r in _records(d)] == [1, 2]  # not only [1]
    _same_records(_records(b)[:2], _records(d))
    run(_cfg(eval_in_chunk=True), d, tensorboard=False, resume=True)
    _same_records(_records(b), _records(d))


def test_eval_in_chunk_needs_one_device():
    with pytest.raises(ValueError, match=r"train.eval_in_chunk=True .*num_devices=1"):
        _cfg(eval_in_chunk=True, num_devices=2)
    with pytest.raises(ValueError, match="train.eval_in_chunk='yes' is not allowed; choose true or false"):
        _cfg(eval_in_chunk="yes")
