"""The loop's evaluation (agents.training.evaluation): episodes riding in the training physics batch (overlap)
change no training and report what an evaluation after each chunk reports, chunks later; a drain gives the numbers
of the lanes still in flight; a run's records are the same in both modes, resumed or not."""

import jax
import numpy as np
import pytest
from conftest import jit_quick, tiny_point_cfg

from agents.algos import make_agent
from agents.host.compile import compiler_options
from agents.host.rundir.metrics import read_metrics
from agents.host.runner import run
from agents.training import evaluation as ev
from agents.training.loop import chunk_steps, make_train
from mjx_push import EnvConfig, make_env
from mjx_push.rollout import rollout, start_episodes

VOLATILE = {"wall_s", "env_steps_per_s"}


def test_lanes_span_the_chunks_an_episode_spans():
    assert [ev.lanes_for(n, 50) for n in (1, 25, 31, 49, 50, 51, 500)] == [50, 2, 2, 2, 1, 1, 1]


def _chunks(cfg, mode, n, merge=False, seed=0):
    """``n`` chunks of the loop in ``mode``, compiled as build_program compiles them (vmapped over one seed, the
    chunk at its CPU optimisation level): [(metrics, evaluation)], the last state, the trainer."""
    trainer = make_train(cfg.train, make_env(cfg.env), make_agent(cfg.agent), mode, merge)
    one = lambda t: jax.tree.map(lambda x: x[0], t)
    ts = jit_quick(jax.vmap(trainer.prefill))(jit_quick(jax.vmap(trainer.init))(jax.random.PRNGKey(seed)[None]))
    options = compiler_options("cpu", "train_chunk")
    chunk = jax.jit(jax.vmap(trainer.train_chunk, in_axes=(0, 0, None)), donate_argnums=0, compiler_options=options)
    out = []
    for i in range(n):
        ts, m, e = chunk(ts, jax.random.fold_in(jax.random.PRNGKey(7), i)[None], np.int32(i))
        out.append(one(jax.device_get((m, e))))
    return out, one(ts), trainer


def _same_training(a, b, rtol=0.0):
    for (ma, _), (mb, _) in zip(a, b):
        assert ma.keys() == mb.keys()
        for k in ma:
            if rtol:
                np.testing.assert_allclose(ma[k], mb[k], rtol=rtol, atol=1e-6, err_msg=k)
            else:
                assert np.array_equal(ma[k], mb[k]), (k, ma[k], mb[k])


@pytest.fixture(scope="module")
def point_runs():
    """The tiny point config in chunks of 8 vector steps (episodes of 20 span 3): after, overlap and none."""
    cfg = tiny_point_cfg(algo="sac", train={"eval_every": 32, "total_env_steps": 80 + 6 * 32})
    assert chunk_steps(cfg.train) == 8 and ev.lanes_for(8, cfg.env.episode_length) == 3
    return cfg, {mode: _chunks(cfg, mode, 6) for mode in ("after", "overlap", "none")}


def test_overlap_changes_no_training_and_reports_each_chunk_three_chunks_later(point_runs):
    cfg, runs = point_runs
    (after, _, _), (overlap, _, _), (none, _, _) = runs["after"], runs["overlap"], runs["none"]
    _same_training(after, overlap)  # every training metric to the bit, whichever way the loop evaluates
    _same_training(after, none, rtol=1e-4)  # without evaluation (benchmark train's baseline): another program
    assert all(e is None for _, e in none)
    assert [int(e["eval_chunk"]) for _, e in after] == [0, 1, 2, 3, 4, 5]
    assert [int(e["eval_chunk"]) for _, e in overlap] == [-1, -1, -1, 0, 1, 2]  # three lanes in flight
    for i in range(3):  # the lane of chunk i's policy reports what the evaluation after chunk i did
        got, want = overlap[i + 3][1], after[i][1]
        assert got["eval_success"] == want["eval_success"]
        np.testing.assert_allclose(got["eval_final_distance"], want["eval_final_distance"], rtol=1e-6)


def test_a_drain_gives_what_the_lanes_in_flight_would_report(point_runs):
    _, runs = point_runs
    (after, _, _), (_, ts, trainer) = runs["after"], runs["overlap"]
    drained = jax.device_get(jit_quick(trainer.drain)(ts))  # lanes youngest first: chunks 5, 4, 3
    assert drained["eval_chunk"].tolist() == [5, 4, 3]
    for j, i in enumerate((5, 4, 3)):
        assert drained["eval_success"][j] == after[i][1]["eval_success"]
        np.testing.assert_allclose(drained["eval_final_distance"][j], after[i][1]["eval_final_distance"], rtol=1e-6)


def test_lanes_in_the_training_batch_step_as_in_their_own():
    """VecEnv.step's merge: riders in the slots' physics batch (one engine call) or in a vmap of their own give
    the same next states, slots and riders alike (MuJoCo C physics, float32 observations to rounding)."""
    from mjx_push.wrappers import VecEnv

    env = make_env(EnvConfig(task="push", backend="mujoco"))
    venv = VecEnv(env, 3)
    slots = venv.reset(jax.random.PRNGKey(0))
    riders = start_episodes(env, 5, jax.random.PRNGKey(1)).state
    a = jax.random.uniform(jax.random.PRNGKey(2), (3, 3), minval=-1, maxval=1)
    b = jax.random.uniform(jax.random.PRNGKey(3), (5, 3), minval=-1, maxval=1)
    merged = jit_quick(lambda s, r: venv.step(s, a, (r, b), merge=True))(slots, riders)
    apart = jit_quick(lambda s, r: venv.step(s, a, (r, b), merge=False))(slots, riders)
    alone = jit_quick(lambda s: venv.step(s, a))(slots)
    for x, y, z in zip(jax.tree.leaves(merged[0]), jax.tree.leaves(apart[0]), jax.tree.leaves(alone)):
        np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float), rtol=1e-6, atol=1e-7)
        assert np.array_equal(np.asarray(y), np.asarray(z))  # apart: the slots' arithmetic as without riders
    for x, y in zip(jax.tree.leaves(merged[1]), jax.tree.leaves(apart[1])):
        np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float), rtol=1e-6, atol=1e-7)
    # and a rider stepped this way is the rollout's episode: the same first step
    ref = rollout(env, lambda obs, _: b, 5, jax.random.PRNGKey(1), record=lambda s, act, nxt, live: nxt.obs)
    np.testing.assert_allclose(
        np.asarray(apart[1].obs["observation"]), np.asarray(ref.records["observation"][0]), rtol=1e-6, atol=1e-7
    )


def _stable(d):
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in read_metrics(d)]


def test_a_run_records_the_same_in_either_mode_resumed_or_not(tmp_path):
    """Through the runner: overlap's records (each chunk's training metrics with its own policy's evaluation, the
    last chunks' drained at the end) equal after's; a run stopped and resumed mid-flight (its pending records in
    the checkpoint) writes the same records again; summary.json's final success is the last chunk's."""
    base = {"eval_every": 32, "total_env_steps": 80 + 5 * 32}
    ck = {"every_chunks": 1, "keep": 2}
    after = tiny_point_cfg(algo="tqc", train={**base, "evaluation": "after"}, checkpoint=ck)
    overlap = tiny_point_cfg(algo="tqc", train={**base, "evaluation": "overlap"}, checkpoint=ck)
    a, o, r = (str(tmp_path / n) for n in "aor")
    sa, so = run(after, a), run(overlap, o)
    ra, ro = _stable(a), _stable(o)
    assert [x["chunk"] for x in ro] == [1, 2, 3, 4, 5]
    for x, y in zip(ra, ro):
        assert x.keys() == y.keys()
        for k in x:
            if k.startswith("eval_final_distance"):
                np.testing.assert_allclose(x[k], y[k], rtol=1e-6)
            else:
                assert x[k] == y[k], (k, x[k], y[k])
    assert so["final_eval_success"] == sa["final_eval_success"] == ro[-1]["eval_success"]
    assert run(overlap, r, stop_after_chunks=4)["chunks"] == 4  # stopped: its lanes drained, records 1-4
    assert [x["chunk"] for x in read_metrics(r)] == [1, 2, 3, 4]
    resumed = run(overlap, r, resume=True)
    assert resumed["complete"] and _stable(r) == ro


def test_a_checkpoint_keeps_the_chunks_whose_evaluation_is_in_flight(tmp_path):
    """A run killed after a checkpoint whose chunks' evaluations were in flight: the resume drops what was logged
    after the checkpoint and writes those chunks' records once their lanes end, each once."""
    import json
    import os

    from agents.host.rundir.checkpoint import Checkpointer

    cfg = tiny_point_cfg(
        algo="sac",
        train={"eval_every": 32, "total_env_steps": 80 + 6 * 32, "evaluation": "overlap"},
        checkpoint={"every_chunks": 2, "keep": 5},
    )
    full, d = str(tmp_path / "full"), str(tmp_path / "d")
    run(cfg, full)
    run(cfg, d)
    ck = Checkpointer(d, cfg.checkpoint)
    ck.mgr.delete(6)  # as if killed after chunk 5: the newest checkpoint is chunk 4's
    ck.close()
    from conftest import restore_step

    _, meta = restore_step(d, cfg, 4)
    assert sorted(int(k) for k in meta["pending"]) == [1, 2, 3]  # 0-based: chunks 2, 3, 4 were in flight
    with open(os.path.join(d, "summary.json")) as f:
        assert json.load(f)["complete"]
    resumed = run(cfg, d, resume=True)
    assert resumed["complete"] and _stable(d) == _stable(full)


def test_an_overlapping_run_stops_on_a_confirmed_policy_with_every_record(tmp_path):
    """stop_at_success with overlap: the streak is of earlier chunks' policies, so the stopping policy is always
    checked; the run then drains its lanes, so the last record is the stopping chunk's, each chunk's written once."""
    from conftest import POINT_ENV, POINT_TRAIN

    from agents.config import build

    cfg = build(
        {
            "env": POINT_ENV,
            "agent": {"algo": "sac", "hidden_sizes": [64, 64]},
            "train": {
                **POINT_TRAIN,
                "total_env_steps": 24000,
                "stop_at_success": 0.9,
                "stop_patience": 2,
                "stop_confirm_episodes": 0,  # with overlap a check of eval_episodes runs anyway
                "evaluation": "overlap",
            },
            "tensorboard": False,
        }
    )
    summary = run(cfg, str(tmp_path))
    recs = read_metrics(str(tmp_path))
    assert summary["stopped_by"] == "stop_at_success" and not summary["complete"], summary
    assert [r["chunk"] for r in recs] == list(range(1, summary["chunks"] + 1))
    confirmation = summary["stop_confirmation"]
    assert confirmation["held"] and confirmation["episodes"] == cfg.train.eval_episodes
    assert confirmation["env_steps"] == recs[-1]["env_steps"] == summary["env_steps"]
    assert summary["final_eval_success"] == recs[-1]["eval_success"]
