"""Checkpoint and resume: 2 chunks == 1 chunk + resume + 1 chunk, exactly (on CPU)."""

import csv
import json
import os

import jax
import numpy as np
import pytest
from conftest import POINT_ENV, TINY_TRAIN, checkpoint_steps

from agents.config import build as build_config
from agents.host.rundir.checkpoint import Checkpointer
from agents.host.rundir.config import load_run_config
from agents.host.rundir.metrics import read_metrics
from agents.host.runner import run

CFG = {
    "env": POINT_ENV,
    "agent": dict(algo="tqc", hidden_sizes=[16], n_quantiles=5, top_quantiles_to_drop=1),
    "train": {**TINY_TRAIN, "num_seeds": 2},
    "checkpoint": dict(every_chunks=1, keep=2),
    "tensorboard": False,
}


def _records(d):
    return read_metrics(d)  # the finished lines of its metrics.jsonl


@pytest.mark.parametrize("save_buffer", [True])
def test_resume_is_exact(tmp_path, save_buffer):
    cfg = build_config({**CFG, "checkpoint": {**CFG["checkpoint"], "save_buffer": save_buffer}})
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    full = run(cfg, a)
    part = run(cfg, b, stop_after_chunks=1)
    assert part["chunks"] == 1 and not part["complete"]
    # a crash after chunk 1's checkpoint may have logged more, the last line cut off by the crash
    # (or a full disk): resume must drop it all
    for name, text in (
        ("metrics.jsonl", json.dumps({"chunk": 2, "bogus": True}) + '\n{"chunk": 3, "bo'),
        ("metrics.csv", "2,0.5\n3,0."),
    ):
        with open(os.path.join(b, name), "a") as f:
            f.write(text)
    from agents.config import run_dict
    from agents.host.program import resolved

    assert run_dict(load_run_config(b)) == run_dict(resolved(cfg))  # train.evaluation=auto stored as it resolved
    resumed = run(load_run_config(b), b, resume=True)
    assert resumed["complete"] and full["complete"]
    ra, rb_ = _records(a), _records(b)
    assert [r["chunk"] for r in rb_] == [1, 2, 3]
    with open(os.path.join(b, "metrics.csv")) as f:
        assert [int(r["chunk"]) for r in csv.DictReader(f)] == [1, 2, 3]
    for x, y in zip(ra, rb_):
        for k in ("env_steps", "grad_steps", "eval_success", "critic_loss", "actor_loss", "alpha", "train_success"):
            assert x[k] == y[k], (k, x[k], y[k])
    # and the saved parameters are bit-identical
    ta = Checkpointer(a, cfg.checkpoint)
    tb = Checkpointer(b, cfg.checkpoint)
    assert ta.latest() == tb.latest() == 3
    import jax

    from agents.host.program import build_program

    program = build_program(cfg)
    template = program.prefill(program.init(program.seed_keys()))
    sa, _ = ta.restore(template)
    sb, _ = tb.restore(jax.tree.map(np.asarray, template))
    agent_only, env_steps = ta.restore_agent(template)  # what evaluate/export/video read
    assert all(
        np.array_equal(np.asarray(x), np.asarray(y))
        for x, y in zip(jax.tree.leaves(agent_only), jax.tree.leaves(sa.agent))
    )
    assert np.array_equal(np.asarray(env_steps), np.asarray(sa.env_steps))
    ta.close(), tb.close()
    la, lb = jax.tree.leaves(sa.agent), jax.tree.leaves(sb.agent)
    assert all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(la, lb))
    # keep=2: only the last two checkpoints remain
    assert sorted(os.listdir(os.path.join(a, "checkpoints"))) == ["2", "3"]


def test_a_finished_run_trained_on_equals_one_trained_straight(tmp_path):
    """resume=<dir> with a larger train.total_env_steps trains a finished run on: its records are those of a run
    started with that many env steps; its config.json keeps the new total; fewer is refused, and so is more set
    through a preset; resume=auto with the run's former total continues it as it now is."""
    import dataclasses

    from agents.host.rundir.config import choose_run
    from agents.host.rundir.metrics import is_complete

    three = build_config(CFG)
    total = three.train.total_env_steps + three.train.eval_every  # one chunk more
    four = dataclasses.replace(three, train=dataclasses.replace(three.train, total_env_steps=total))
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    straight = run(four, a)
    assert run(three, b)["complete"] and is_complete(b) and not is_complete(b, total)
    key, job = {"train.total_env_steps"}, str(tmp_path / "job")
    with pytest.raises(ValueError, match="train.total_env_steps: stored"):  # set through a preset: refused
        choose_run(dataclasses.replace(four, resume=b), job, key)
    cfg, run_dir, resuming = choose_run(dataclasses.replace(four, resume=b), job, key, key)
    assert (run_dir, resuming, cfg.train.total_env_steps) == (b, True, total)
    on = run(cfg, b, resume=True)
    assert on["complete"] and on["env_steps"] == straight["env_steps"] and is_complete(b, total)
    assert load_run_config(b).train.total_env_steps == total
    ra, rb = _records(a), _records(b)
    assert [r["chunk"] for r in rb] == [1, 2, 3, 4]
    for x, y in zip(ra, rb):
        for k in ("env_steps", "grad_steps", "eval_success", "critic_loss", "actor_loss", "train_success"):
            assert x[k] == y[k], (k, x[k], y[k])
    fewer = dataclasses.replace(three, resume=b)
    with pytest.raises(ValueError, match="fewer than the run's own"):
        choose_run(fewer, job, key, key)
    again, _, resuming = choose_run(dataclasses.replace(three, resume="auto"), b, set(), set())  # a requeue
    assert resuming and again.train.total_env_steps == total


def test_bad_checkpoint_config():
    with pytest.raises(ValueError, match="checkpoint.keep"):
        build_config({**CFG, "checkpoint": {"keep": 0}})


def test_restore_into_another_state_layout_says_so(tmp_path):
    """A checkpoint written by a version whose TrainState had other fields gets a message that says
    so (and what to do), not only orbax's tree diff."""
    import jax.numpy as jnp

    from agents.config import CheckpointConfig
    from agents.host.rundir.checkpoint import Checkpointer

    ck = Checkpointer(str(tmp_path), CheckpointConfig(every_chunks=1, keep=1, save_buffer=True))
    ck.save(1, {"agent": {"w": jnp.ones((3,))}}, {"chunk": 1})
    ck.close()
    ck = Checkpointer(str(tmp_path), CheckpointConfig(every_chunks=1, keep=1, save_buffer=True))
    try:
        restored, _ = ck.restore({"agent": {"w": jnp.zeros((3,))}})
        assert float(restored["agent"]["w"][0]) == 1.0
        with pytest.raises(ValueError, match="other fields than this version"):
            ck.restore({"agent": {"w": jnp.zeros((3,)), "new": jnp.zeros((2,))}})
    finally:
        ck.close()


@pytest.mark.parametrize("save_buffer", [True, False])
def test_restore_agent_reads_only_the_agent(tmp_path, save_buffer):
    """restore_agent gives the saved agent and env steps, whatever else the checkpoint holds."""
    import jax.numpy as jnp
    from flax import struct

    from agents.config import CheckpointConfig

    @struct.dataclass
    class State:
        agent: dict
        buffer: jnp.ndarray
        key: jnp.ndarray
        env_steps: jnp.ndarray
        grad_steps: jnp.ndarray

    saved = State(
        {"w": jnp.arange(3.0), "b": {"c": jnp.full((2,), 7.0)}},
        jnp.ones((50, 4)),
        jnp.zeros((2,), jnp.uint32),
        jnp.array([40, 40]),
        jnp.array([5, 5]),
    )
    cc = CheckpointConfig(every_chunks=1, keep=1, save_buffer=save_buffer)
    ck = Checkpointer(str(tmp_path), cc)
    ck.save(1, saved, {"chunk": 1})
    ck.close()
    zero = jax.tree.map(jnp.zeros_like, saved)
    ck = Checkpointer(str(tmp_path), cc)
    try:
        agent, env_steps = ck.restore_agent(zero)
    finally:
        ck.close()
    assert np.array_equal(np.asarray(agent["w"]), [0.0, 1.0, 2.0]) and float(agent["b"]["c"][1]) == 7.0
    assert np.array_equal(np.asarray(env_steps), [40, 40])


def _damage(step_dir):
    """Cut the largest file of a checkpoint in half (a crash or a full disk mid-copy)."""
    files = [os.path.join(r, f) for r, _, fs in os.walk(step_dir) for f in fs]
    big = max(files, key=os.path.getsize)
    with open(big, "r+b") as f:
        f.truncate(os.path.getsize(big) // 2)


def test_resume_skips_a_damaged_checkpoint_and_fails_in_one_line_without_one(tmp_path, capsys):
    cfg = build_config({**CFG, "checkpoint": {**CFG["checkpoint"], "keep": 3}})
    d = str(tmp_path / "run")
    run(cfg, d, stop_after_chunks=2)  # checkpoints after chunks 1 and 2
    _damage(os.path.join(d, "checkpoints", "2"))
    summary = run(cfg, d, resume=True)  # continues from chunk 1, then trains chunks 2 and 3
    out = capsys.readouterr().out
    assert "the checkpoint(s) after chunk 2 could not be read" in out and "continuing from the one after chunk 1" in out
    assert summary["complete"] and [r["chunk"] for r in _records(d)] == [1, 2, 3]
    for step in checkpoint_steps(os.path.join(d, "checkpoints")):
        _damage(os.path.join(d, "checkpoints", str(step)))
    with pytest.raises(ValueError, match="resume: no checkpoint in .* can be read"):
        run(cfg, d, resume=True)


def test_state_template_is_the_state_after_prefill_and_chunks():
    """A checkpoint's template is built from init's shapes alone: prefill and the chunk must keep them (with a
    sweep, whose values init's state carries per seed)."""
    from agents.host.program import build_program, state_template

    cfg = build_config({**CFG, "sweep": {"critic_lr": [1e-3, 5e-4]}})
    program = build_program(cfg)
    after = jax.eval_shape(program.prefill, program.state_shapes())
    after_chunk, *_ = jax.eval_shape(program.train_chunk, after, program.eval_keys(0), np.int32(0))
    template = state_template(cfg)
    for other in (after, after_chunk):
        assert jax.tree.structure(template) == jax.tree.structure(other)
        assert [(t.shape, t.dtype) for t in jax.tree.leaves(template)] == [
            (o.shape, o.dtype) for o in jax.tree.leaves(other)
        ]
