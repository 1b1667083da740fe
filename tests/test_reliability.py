"""Faults a run must survive or stop cleanly on (docs/RELIABILITY.md): SIGKILL and resume, bad
configs, memory that does not fit, non-finite states / losses / parameters / actions, and
determinism of CPU runs. Everything uses the 2-D point task and tiny networks."""

import json
import math
import os
import random
import signal
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import all_finite, jit_quick, train_py

from agents.replay import buffer as rb
from agents.algos import make_agent
from agents.host.checkpoint import Checkpointer
from agents.config import chunk_steps
from agents.replay.loop import make_train, param_health
from agents.host.memory import MemoryBudgetError, check_fits, estimate_bytes
from agents.host.metrics import read_metrics
from agents.config import build as build_config
from agents.host.settings import load_run_config
from agents.host.program import build_program, state_template
from agents.host.runner import run
from mjx_push import make_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TMP_SUFFIX = ".orbax-checkpoint-tmp"

POINT_ENV = dict(task="point", distance_threshold=0.1, episode_length=20, action_scale=0.15)
TINY_TRAIN = dict(num_envs=4, total_env_steps=80 + 3 * 40, batch_size=16, buffer_size=400, learning_starts=80,
                  eval_every=40, eval_episodes=4)


def _cfg(algo="sac", train=None, agent=None, **top):
    return build_config({"env": POINT_ENV, "agent": {"algo": algo, "hidden_sizes": [8], **(agent or {})},
                         "train": {**TINY_TRAIN, **(train or {})}, "tensorboard": False, **top})


def _records(d):
    return read_metrics(d)  # the finished lines of its metrics.jsonl


def _template(cfg):
    """ShapeDtypeStructs of the vmapped TrainState (nothing compiled or allocated)."""
    return state_template(cfg)


def _restore_step(run_dir, cfg, step, template):
    ck = Checkpointer(run_dir, cfg.checkpoint)
    try:
        ck.latest = lambda: step  # restore this step rather than the newest
        return ck.restore(template)
    finally:
        ck.close()


# --------------------------------------------------------------------------- 1. kill and resume

KILL_ARGS = ["algo=sac", "env=point", "agent.hidden_sizes=[8]", "train.num_envs=4",
             f"train.total_env_steps={80 + 40 * 40}", "train.batch_size=16", "train.buffer_size=400",
             "train.learning_starts=80", "train.eval_every=40", "train.eval_episodes=4",
             "checkpoint.every_chunks=1", "checkpoint.keep=3", "tensorboard=false"]
N_KILL_CHUNKS = 40

# A child that runs train.py with orbax's final rename of a checkpoint (tmp dir -> step dir)
# stalled: it writes the step to $STALL_MARKER and sleeps, so the parent kills it mid-write.
STALL_CHILD = r"""
import asyncio, os, runpy, sys
from mjx_push import xla_flags
xla_flags.configure()
from orbax.checkpoint._src.path import atomicity
orig = atomicity.AtomicRenameTemporaryPath.finalize
async def stalled(self):
    if atomicity.TMP_DIR_SUFFIX in self.get().name and self.get_final().name.isdigit():  # the step dir
        with open(os.environ["STALL_MARKER"], "w") as f:
            f.write(self.get_final().name)
        await asyncio.sleep(3600)
    return await orig(self)
atomicity.AtomicRenameTemporaryPath.finalize = stalled
sys.argv = ["train.py", *sys.argv[1:]]
runpy.run_path(os.path.join(os.getcwd(), "train.py"), run_name="__main__")
"""


def _env():
    return {**os.environ, "JAX_PLATFORMS": "cpu"}


def _popen(args, log_path, child=None, extra_env=None):
    cmd = [sys.executable, "-c", child, *args] if child else [sys.executable, os.path.join(ROOT, "train.py"), *args]
    log = open(log_path, "w")
    return subprocess.Popen(cmd, cwd=ROOT, env={**_env(), **(extra_env or {})}, stdout=log, stderr=subprocess.STDOUT)


def _wait_for(pred, proc, timeout, what):
    t0 = time.time()
    while not pred():
        if proc.poll() is not None:
            raise AssertionError(f"the run exited (rc {proc.returncode}) before {what}")
        if time.time() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def _steps(ck_dir):
    return sorted(int(n) for n in os.listdir(ck_dir) if n.isdigit()) if os.path.isdir(ck_dir) else []


def _tmps(ck_dir):
    return [n for n in os.listdir(ck_dir) if TMP_SUFFIX in n] if os.path.isdir(ck_dir) else []


def _resumed_from(log_path):
    text = open(log_path).read()
    for line in text.splitlines():
        if "from the checkpoint after chunk" in line:
            return int(line.rsplit(" ", 1)[1])
    raise AssertionError(f"no resume line in the log:\n{text[-3000:]}")


def test_sigkill_anywhere_and_mid_checkpoint_then_resume(tmp_path):
    rng = random.Random()
    delay = rng.uniform(0.0, 1.5)
    run_dir, ck = str(tmp_path / "run"), str(tmp_path / "run" / "checkpoints")
    base = [*KILL_ARGS, f"hydra.run.dir={run_dir}"]

    # (1) SIGKILL at a random moment after the first checkpoint is complete.
    p = _popen(base, tmp_path / "1.log")
    _wait_for(lambda: 1 in _steps(ck), p, 300, "the first checkpoint")
    time.sleep(delay)
    assert p.poll() is None, f"the run finished within {delay:.2f}s of its first checkpoint; make it longer"
    p.send_signal(signal.SIGKILL)
    p.wait()
    after_1 = _steps(ck)
    assert after_1, "the first checkpoint is gone"
    assert load_run_config(run_dir).train.total_env_steps == 80 + 40 * 40

    # (2) resume, and SIGKILL while orbax is writing the next checkpoint (its tmp dir exists,
    # the rename to the step dir has not happened).
    marker = str(tmp_path / "stalled")
    resume = [f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'hydra2'}"]
    p = _popen(resume, tmp_path / "2.log", child=STALL_CHILD, extra_env={"STALL_MARKER": marker})
    _wait_for(lambda: os.path.exists(marker) and open(marker).read(), p, 300, "a checkpoint write")
    stalled_step = int(open(marker).read())
    assert _tmps(ck), os.listdir(ck)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert _resumed_from(tmp_path / "2.log") == max(after_1), "did not resume from the last complete checkpoint"
    after_2 = _steps(ck)
    assert stalled_step not in after_2 and _tmps(ck), "the half-written checkpoint should be left as a tmp dir"
    n_logged = len(_records(run_dir))
    assert n_logged >= stalled_step  # chunks past the last complete checkpoint were logged and must go

    # (3) resume again: it must ignore the half-written one and finish.
    p = train_py(*resume[:1], f"hydra.run.dir={tmp_path / 'hydra3'}", timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    (tmp_path / "3.log").write_text(p.stdout + p.stderr)
    assert _resumed_from(tmp_path / "3.log") == max(after_2)
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["complete"] and summary["chunks"] == N_KILL_CHUNKS

    recs = _records(run_dir)
    assert [r["chunk"] for r in recs] == list(range(1, N_KILL_CHUNKS + 1)), "gaps or duplicates in metrics.jsonl"
    assert [r["env_steps"] for r in recs] == [80 + 40 * c for c in range(1, N_KILL_CHUNKS + 1)]
    # no tmp dir is left and every kept checkpoint is complete, loadable and finite
    assert not _tmps(ck), os.listdir(ck)
    cfg = load_run_config(run_dir)
    template = _template(cfg)
    kept = _steps(ck)
    assert kept[-1] == N_KILL_CHUNKS and len(kept) <= cfg.checkpoint.keep
    for step in kept:
        assert os.path.exists(os.path.join(ck, str(step), "commit_success.txt"))
        state, meta = _restore_step(run_dir, cfg, step, template)
        assert meta["chunk"] == step and int(np.asarray(state.env_steps)[0]) == 80 + 40 * step
        assert all_finite(state.agent)


def test_resuming_a_finished_run_keeps_its_results(tmp_path):
    cfg, d = _cfg(), str(tmp_path / "run")
    first = run(cfg, d)
    again = run(cfg, d, resume=True)
    assert again["complete"] and again["stopped_by"] is None
    for k in ("final_eval_success", "env_steps", "chunks"):
        assert again[k] == first[k] and first[k] is not None, k
    assert len(_records(d)) == first["chunks"]


def test_sigterm_checkpoints_the_chunk_and_resume_finishes(tmp_path):
    """A preemption (SIGTERM) stops after the chunk in progress, with a checkpoint of it: nothing
    logged is lost, the exit code says so (128 + 15), and resume= finishes the run."""
    run_dir, ck = str(tmp_path / "run"), str(tmp_path / "run" / "checkpoints")
    args = [*KILL_ARGS, "checkpoint.every_chunks=0", f"hydra.run.dir={run_dir}"]  # no periodic saves
    p = _popen(args, tmp_path / "1.log")
    metrics = os.path.join(run_dir, "metrics.jsonl")
    _wait_for(lambda: os.path.exists(metrics) and len(_records(run_dir)) >= 2, p, 300, "two chunks")
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=120) == 128 + signal.SIGTERM, open(tmp_path / "1.log").read()[-3000:]
    n = len(_records(run_dir))
    assert n < N_KILL_CHUNKS, "the run finished before the signal; make it longer"
    assert _steps(ck) == [n], (_steps(ck), n)  # the chunk it stopped after, and only that one
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["stopped_by"] == "SIGTERM" and not summary["complete"] and summary["chunks"] == n
    log = open(tmp_path / "1.log").read()
    assert "resume=" in log
    assert "SIGTERM received: finishing the chunk in progress" in log  # acknowledged, not silent

    p = train_py(f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'hydra2'}", timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert f"from the checkpoint after chunk {n}" in p.stdout + p.stderr
    recs = _records(run_dir)
    assert [r["chunk"] for r in recs] == list(range(1, N_KILL_CHUNKS + 1)), "gaps or duplicates in metrics.jsonl"
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["complete"] and summary["stopped_by"] is None


# --------------------------------------------------------------------------- 2. config validation

BASE = {"env": dict(POINT_ENV), "agent": {"algo": "sac"},
        "train": dict(num_envs=8, total_env_steps=6000, batch_size=128, buffer_size=20000, learning_starts=400,
                      updates_per_env_step=0.25, eval_every=800, eval_episodes=64)}

# (override, key named, value shown, what is allowed)
BAD = [
    ({"train": {"matmul_precision": "fp8"}}, "train.matmul_precision", "'fp8'", "choose one of"),
    ({"train": {"update_unroll": 0}}, "train.update_unroll", "0", "integer >= 1"),
    ({"train": {"matmul_precision": "fp8"}}, "train.matmul_precision", "'fp8'", "choose one of"),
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
    ({"train": {"buffer_size": 100, "batch_size": 512}}, "train.buffer_size", "100", ">= train.batch_size (512)"),
    ({"train": {"buffer_size": 200, "batch_size": 16}}, "train.buffer_size", "200", "2 episodes per env slot"),
    ({"train": {"bogus": 1}}, "train.bogus", "1", "train.* keys are"),
    ({"agent": {"algo": "ppo"}}, "agent.algo", "'ppo'", "choose one of"),
    ({"agent": {"gamma": 1.5}}, "agent.gamma", "1.5", "in [0, 1]"),
    ({"agent": {"tau": 0.0}}, "agent.tau", "0.0", "in (0, 1]"),
    ({"agent": {"actor_lr": -1e-3}}, "agent.actor_lr", "-0.001", "finite number > 0"),
    ({"agent": {"critic_lr": float("inf")}}, "agent.critic_lr", "inf", "finite number > 0"),
    ({"agent": {"hidden_sizes": []}}, "agent.hidden_sizes", "[]", "non-empty list"),
    ({"agent": {"algo": "tqc", "top_quantiles_to_drop": 25}}, "agent.top_quantiles_to_drop", "25", "[0, 24]"),
    ({"agent": {"log_std_max": -30.0}}, "agent.log_std_max", "-30.0", "> log_std_min"),
    ({"agent": {"wings": 2}}, "agent.wings", "2", "agent.* keys are"),
    ({"env": {"reward_type": "shaped"}}, "env.reward_type", "'shaped'", "choose one of"),
    ({"env": {"task": "reach"}}, "env.task", "'reach'", "choose one of"),
    ({"env": {"distance_threshold": float("inf")}}, "env.distance_threshold", "inf", "finite number > 0"),
    ({"env": {"episode_length": True}}, "env.episode_length", "True", "integer >= 1"),
    ({"env": {"action_scale": -0.1}}, "env.action_scale", "-0.1", "> 0"),
    ({"checkpoint": {"keep": 0}}, "checkpoint.keep", "0", "integer >= 1"),
    ({"checkpoint": {"every_chunks": -1}}, "checkpoint.every_chunks", "-1", "integer >= 0"),
    ({"checkpoint": {"save_buffer": "yes"}}, "checkpoint.save_buffer", "'yes'", "true or false"),
    ({"seed": -1}, "seed", "-1", "integer >= 0"),
    ({"seed": 2**32}, "seed", str(2**32), "[0, "),
    ({"sede": 3}, "sede", "3", "top-level keys are"),
]


@pytest.mark.parametrize("override, key, shown, allowed", BAD, ids=[f"{b[1]}={b[2]}" for b in BAD])
def test_bad_config_names_key_value_and_what_is_allowed(override, key, shown, allowed):
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    for section, vals in override.items():
        d[section] = {**d.get(section, {}), **vals} if isinstance(vals, dict) else vals
    with pytest.raises(ValueError) as e:
        build_config(d)
    msg = str(e.value)
    assert f"{key}={shown}" in msg, msg
    assert allowed in msg, msg


def test_base_config_is_valid():
    build_config(BASE)


@pytest.mark.parametrize(
    "args, key",
    [
        (["train.buffer_size=100", "train.batch_size=512"], "train.buffer_size=100"),
        (["agent.gamma=1.5"], "agent.gamma=1.5"),
    ],
)
def test_train_py_bad_config_exits_2_before_compiling(args, key, tmp_path):
    t0 = time.time()
    p = train_py("env=point", *args, f"out_dir={tmp_path}", timeout=300)
    assert p.returncode == 2, p.stdout + p.stderr
    assert key in p.stderr and "is not allowed" in p.stderr, p.stderr
    assert "run directory" not in p.stdout and "compile" not in p.stdout  # the runner never started
    for d, _, files in os.walk(tmp_path):
        assert "metrics.jsonl" not in files and "checkpoints" not in os.listdir(d)
    assert time.time() - t0 < 120


# --------------------------------------------------------------------------- 3. memory


def test_buffer_estimate_equals_allocated_bytes():
    cfg = _cfg(train={"num_seeds": 2})
    trainer = build_program(cfg).trainer
    est = estimate_bytes(cfg, trainer.venv, trainer.spec)
    env = make_env(cfg.env)
    buf = rb.init(cfg.train.buffer_size, cfg.train.num_envs, env.episode_length, env.observation_size,
                  env.goal_size, env.action_size)
    assert est["buffer"] == sum(x.nbytes for x in jax.tree.leaves(buf))
    ts = jit_quick(trainer.init)(jax.random.PRNGKey(0))
    assert est["agent_state"] == sum(x.nbytes for x in jax.tree.leaves(ts.agent))
    assert est["env_state"] == sum(x.nbytes for x in jax.tree.leaves(jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 4))))
    assert est["total"] == 2 * est["per_seed"] and est["per_seed"] > est["buffer"] + est["agent_state"]


def test_absurd_buffer_fails_before_allocating(tmp_path, monkeypatch):
    import agents.host.memory as memory
    import agents.host.program as program

    # a fixed device size, so the suggestion and the re-check see the same budget (MemAvailable moves)
    monkeypatch.setattr(memory, "device_memory_bytes", lambda: 8 << 30)
    cfg = _cfg(train={"buffer_size": 10**12})  # 10**12 transitions: ~0.2 TB for the point task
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
    small = _cfg(train={"buffer_size": suggested})
    trainer = build_program(small).trainer
    est = check_fits(small, trainer.venv, trainer.spec)
    assert est["total"] <= est["budget"]


def test_too_many_seeds_names_num_seeds_and_a_count_that_fits():
    cfg = _cfg(train={"num_seeds": 64, "buffer_size": 40_000})
    trainer = build_program(cfg).trainer
    est = estimate_bytes(cfg, trainer.venv, trainer.spec)
    limit = int(est["per_seed"] * 10 / 0.8)  # room for 10 seeds
    with pytest.raises(MemoryBudgetError, match=r"train\.num_seeds=10 fits") as e:
        check_fits(cfg, trainer.venv, trainer.spec, limit_bytes=limit)
    assert "train.buffer_size=" in str(e.value)
    check_fits(_cfg(train={"num_seeds": 10, "buffer_size": 40_000}), trainer.venv, trainer.spec, limit_bytes=limit)


# --------------------------------------------------------------------------- 4. numerical faults


@pytest.fixture(scope="module")
def point_loop():
    cfg = _cfg(train={"num_envs": 4})
    env, agent = make_env(cfg.env), make_agent(cfg.agent)
    trainer = make_train(cfg.train, env, agent)
    ts = jit_quick(trainer.prefill)(jit_quick(trainer.init)(jax.random.PRNGKey(1)))
    return cfg, trainer, jit_quick(trainer.train_chunk), ts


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
    ts_bad = ts.replace(env=bad_env)
    ts2, m = chunk(jax.tree.map(jnp.copy, ts_bad))
    assert float(m["nonfinite_episodes"]) == 1.0
    assert all_finite({k: v for k, v in m.items()}) and float(m["nonfinite_params"]) == 0.0
    assert all_finite(ts2.buffer.obs) and all_finite(ts2.env)
    assert int(jnp.sum(ts2.buffer.fault)) == 1


def test_param_health_counts_nonfinite_leaves(point_loop):
    _, _, _, ts = point_loop
    ok = param_health(ts.agent)
    assert float(ok["nonfinite_params"]) == 0 and math.isfinite(float(ok["param_norm"]))
    leaves, tdef = jax.tree.flatten(ts.agent.critic_opt_state)  # an Adam moment: not in param_norm
    i = next(j for j, x in enumerate(leaves) if jnp.issubdtype(x.dtype, jnp.floating) and x.size)
    leaves[i] = leaves[i].at[(0,) * leaves[i].ndim].set(jnp.nan)
    bad_opt = jax.tree.unflatten(tdef, leaves)
    h = param_health(ts.agent.replace(critic_opt_state=bad_opt))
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
    # a policy whose parameters went NaN: every action is NaN, the env state stays finite,
    # the chunk reports the NaN actions and parameters (the runner then stops the run)
    nan_actor = jax.tree.map(lambda x: x * jnp.nan, ts.agent.actor_params)
    ts2, m = chunk(jax.tree.map(jnp.copy, ts.replace(agent=ts.agent.replace(actor_params=nan_actor))))
    assert float(m["nonfinite_actions"]) == chunk_steps(cfg.train) * cfg.train.num_envs
    assert float(m["nonfinite_params"]) > 0
    assert all_finite(ts2.env) and all_finite(ts2.buffer.obs)


def test_nonfinite_parameters_stop_the_run_and_keep_the_last_checkpoint(tmp_path, monkeypatch):
    cfg = _cfg(algo="sac", checkpoint={"every_chunks": 1, "keep": 5})
    d = str(tmp_path / "r")
    part = run(cfg, d, stop_after_chunks=2)
    assert part["chunks"] == 2

    import agents.host.runner as runner

    class Poisoned(Checkpointer):
        def restore(self, template, **kw):
            ts, meta = super().restore(template, **kw)
            first = lambda x: x.at[(0,) * x.ndim].set(jnp.nan)  # noqa: E731
            leaves, tdef = jax.tree.flatten(ts.agent.critic_params)
            leaves[0] = first(leaves[0])
            return ts.replace(agent=ts.agent.replace(critic_params=jax.tree.unflatten(tdef, leaves))), meta

    monkeypatch.setattr(runner, "Checkpointer", Poisoned)
    with pytest.raises(FloatingPointError) as e:
        run(cfg, d, resume=True)
    msg = str(e.value)
    assert "at chunk 3" in msg and "last good checkpoint" in msg and "(chunk 2)" in msg
    assert "nonfinite_params" in msg and "critic_loss" in msg
    monkeypatch.undo()
    ck_dir = os.path.join(d, "checkpoints")
    assert _steps(ck_dir) == [1, 2] and not _tmps(ck_dir)  # the poisoned chunk 3 was never saved
    state, meta = _restore_step(d, cfg, 2, _template(cfg))
    assert meta["chunk"] == 2 and all_finite(state)


# --------------------------------------------------------------------------- 5. determinism

_VOLATILE = {"wall_s", "env_steps_per_s"}


def _stable(d):
    return [{k: v for k, v in r.items() if k not in _VOLATILE} for r in _records(d)]


def test_same_seed_bit_identical_on_cpu_and_seeds_differ(tmp_path):
    cfg = _cfg(algo="sac")
    a, b, c = (str(tmp_path / n) for n in "abc")
    run(cfg, a)
    run(cfg, b)
    run(_cfg(algo="sac", seed=1), c)
    ra, rb_, rc = _stable(a), _stable(b), _stable(c)
    assert len(ra) == 3 and ra == rb_  # every float compared exactly (JSON keeps full precision)
    assert [r["critic_loss"] for r in ra] != [r["critic_loss"] for r in rc]


def test_a_ctrl_c_in_a_gc_callback_is_noted_and_raised_after_it(monkeypatch):
    """A SIGINT that lands in a garbage-collector callback (XLA's runs while it compiles) is not raised
    there, where Python would print its traceback and go on: it is noted, the compile wait's poll raises it,
    and so does the end of the phase."""
    import gc

    from agents.host.runner import _NotedInterrupt

    ignored = []
    monkeypatch.setattr(sys, "unraisablehook", ignored.append)

    def callback(phase, info):
        if phase == "start" and not noted.hit:
            noted._handler(signal.SIGINT, sys._getframe())  # the signal arriving in this frame

    with pytest.raises(KeyboardInterrupt):
        with _NotedInterrupt() as noted:
            gc.callbacks.append(callback)
            try:
                gc.collect()
            finally:
                gc.callbacks.remove(callback)
            assert noted.hit and not ignored  # noted, nothing raised inside the callback
            with pytest.raises(KeyboardInterrupt):
                noted.raise_if_hit()
    with pytest.raises(KeyboardInterrupt):  # outside a callback it raises at once, as Python's own handler
        with _NotedInterrupt() as noted:
            noted._handler(signal.SIGINT, sys._getframe())
            pytest.fail("not raised")


def test_ctrl_c_while_compiling_exits_cleanly(tmp_path):
    """Ctrl-C before the first chunk (compile, prefill) has nothing to checkpoint: one line that says
    so and how to start again, exit code 130, no traceback."""
    log = tmp_path / "int.log"
    p = _popen(["env=point", "preset=cpu_smoke", "tensorboard=false", f"hydra.run.dir={tmp_path / 'run'}",
                "compile_cache=null"], log)  # a cold compile: still compiling when the signal comes
    _wait_for(lambda: "compiling and prefilling" in open(log).read(), p, 300, "the compile message")
    p.send_signal(signal.SIGINT)
    p.wait(timeout=120)
    text = open(log).read()
    assert p.returncode == 130, text[-3000:]
    assert "interrupted before the first chunk; nothing was trained" in text and "Traceback" not in text, text[-3000:]


def test_a_second_ctrl_c_stops_at_once_with_one_line(tmp_path):
    """The first Ctrl-C asks for a checkpoint after the chunk in progress; a second one, more than 2 s later,
    ends the process at once: one line that says so, exit code 130, the log lines whole."""
    log = tmp_path / "int2.log"
    p = _popen(["env=point", "preset=cpu_smoke", "tensorboard=false", f"hydra.run.dir={tmp_path / 'run'}",
                "train.eval_every=400000", "train.total_env_steps=800000"], log)  # one chunk: tens of seconds
    _wait_for(lambda: "compile+prefill" in open(log).read(), p, 300, "the start of training")
    p.send_signal(signal.SIGINT)
    time.sleep(2.5)
    p.send_signal(signal.SIGINT)
    p.wait(timeout=60)
    text = open(log).read()
    assert p.returncode == 130, text[-3000:]
    assert "SIGINT again: stopping at once" in text and "Traceback" not in text, text[-3000:]
    assert text.endswith("\n")
