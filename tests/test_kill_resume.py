"""A run killed at any moment resumes from its last complete checkpoint; SIGTERM and Ctrl-C stop it
cleanly (docs/RELIABILITY.md). train.py processes on the 2-D point task with tiny networks."""

import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import ROOT, all_finite, checkpoint_steps, restore_step, tiny_point_cfg, train_py, unfinished_checkpoints

from agents.host.rundir.config import load_run_config
from agents.host.rundir.metrics import read_metrics
from agents.host.runner import run

KILL_ARGS = [
    "algo=sac",
    "env=point",
    "agent.hidden_sizes=[8]",
    "train.num_envs=4",
    f"train.total_env_steps={80 + 40 * 40}",
    "train.batch_size=16",
    "train.buffer_size=400",
    "train.learning_starts=80",
    "train.eval_every=40",
    "train.eval_episodes=4",
    "checkpoint.every_chunks=1",
    "checkpoint.keep=3",
    "tensorboard=false",
]
N_KILL_CHUNKS = 40

# A child that runs train.py with orbax's final rename of a checkpoint (tmp dir -> step dir)
# stalled: it writes the step to $STALL_MARKER and sleeps, so the parent kills it mid-write.
STALL_CHILD = r"""
import asyncio, os, runpy, sys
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
    _wait_for(lambda: 1 in checkpoint_steps(ck), p, 300, "the first checkpoint")
    time.sleep(delay)
    assert p.poll() is None, f"the run finished within {delay:.2f}s of its first checkpoint; make it longer"
    p.send_signal(signal.SIGKILL)
    p.wait()
    after_1 = checkpoint_steps(ck)
    assert after_1, "the first checkpoint is gone"
    assert load_run_config(run_dir).train.total_env_steps == 80 + 40 * 40

    # (2) resume, and SIGKILL while orbax is writing the next checkpoint (its tmp dir exists,
    # the rename to the step dir has not happened).
    marker = str(tmp_path / "stalled")
    resume = [f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'hydra2'}"]
    p = _popen(resume, tmp_path / "2.log", child=STALL_CHILD, extra_env={"STALL_MARKER": marker})
    _wait_for(lambda: os.path.exists(marker) and open(marker).read(), p, 300, "a checkpoint write")
    stalled_step = int(open(marker).read())
    assert unfinished_checkpoints(ck), os.listdir(ck)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert _resumed_from(tmp_path / "2.log") == max(after_1), "did not resume from the last complete checkpoint"
    after_2 = checkpoint_steps(ck)
    assert stalled_step not in after_2 and unfinished_checkpoints(ck), (
        "the half-written checkpoint should be left as a tmp dir"
    )
    n_logged = len(read_metrics(run_dir))
    assert n_logged >= stalled_step  # chunks past the last complete checkpoint were logged and must go

    # (3) resume again: it must ignore the half-written one and finish.
    p = train_py(*resume[:1], f"hydra.run.dir={tmp_path / 'hydra3'}", timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    (tmp_path / "3.log").write_text(p.stdout + p.stderr)
    assert _resumed_from(tmp_path / "3.log") == max(after_2)
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["complete"] and summary["chunks"] == N_KILL_CHUNKS

    recs = read_metrics(run_dir)
    assert [r["chunk"] for r in recs] == list(range(1, N_KILL_CHUNKS + 1)), "gaps or duplicates in metrics.jsonl"
    assert [r["env_steps"] for r in recs] == [80 + 40 * c for c in range(1, N_KILL_CHUNKS + 1)]
    # no tmp dir is left and every kept checkpoint is complete, loadable and finite
    assert not unfinished_checkpoints(ck), os.listdir(ck)
    cfg = load_run_config(run_dir)
    kept = checkpoint_steps(ck)
    assert kept[-1] == N_KILL_CHUNKS and len(kept) <= cfg.checkpoint.keep
    for step in kept:
        assert os.path.exists(os.path.join(ck, str(step), "commit_success.txt"))
        state, meta = restore_step(run_dir, cfg, step)
        assert meta["chunk"] == step and int(np.asarray(state.env_steps)[0]) == 80 + 40 * step
        assert all_finite(state.agent)


def test_resuming_a_finished_run_keeps_its_results(tmp_path):
    cfg, d = tiny_point_cfg(), str(tmp_path / "run")
    first = run(cfg, d)
    again = run(cfg, d, resume=True)
    assert again["complete"] and again["stopped_by"] is None
    for k in ("final_eval_success", "env_steps", "chunks"):
        assert again[k] == first[k] and first[k] is not None, k
    assert len(read_metrics(d)) == first["chunks"]


def test_sigterm_checkpoints_the_chunk_and_resume_finishes(tmp_path):
    """A preemption (SIGTERM) stops after the chunk in progress, with a checkpoint of it: nothing
    logged is lost, the exit code says so (128 + 15), and resume= finishes the run."""
    run_dir, ck = str(tmp_path / "run"), str(tmp_path / "run" / "checkpoints")
    args = [*KILL_ARGS, "checkpoint.every_chunks=0", f"hydra.run.dir={run_dir}"]  # no periodic saves
    p = _popen(args, tmp_path / "1.log")
    metrics = os.path.join(run_dir, "metrics.jsonl")
    _wait_for(lambda: os.path.exists(metrics) and len(read_metrics(run_dir)) >= 2, p, 300, "two chunks")
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=120) == 128 + signal.SIGTERM, open(tmp_path / "1.log").read()[-3000:]
    n = len(read_metrics(run_dir))
    assert n < N_KILL_CHUNKS, "the run finished before the signal; make it longer"
    assert checkpoint_steps(ck) == [n], (checkpoint_steps(ck), n)  # the chunk it stopped after, and only that one
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["stopped_by"] == "SIGTERM" and not summary["complete"] and summary["chunks"] == n
    log = open(tmp_path / "1.log").read()
    assert "resume=" in log
    assert "SIGTERM received: finishing the chunk in progress" in log  # acknowledged, not silent

    p = train_py(f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'hydra2'}", timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert f"from the checkpoint after chunk {n}" in p.stdout + p.stderr
    recs = read_metrics(run_dir)
    assert [r["chunk"] for r in recs] == list(range(1, N_KILL_CHUNKS + 1)), "gaps or duplicates in metrics.jsonl"
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    assert summary["complete"] and summary["stopped_by"] is None


def test_a_ctrl_c_in_a_gc_callback_is_noted_and_raised_after_it(monkeypatch):
    """A SIGINT that lands in a garbage-collector callback (XLA's runs while it compiles) is not raised
    there, where Python would print its traceback and go on: it is noted, the compile wait's poll raises it,
    and so does the end of the phase."""
    import gc

    from agents.host.signals import CompileInterrupts

    ignored = []
    monkeypatch.setattr(sys, "unraisablehook", ignored.append)

    def callback(phase, info):
        if phase == "start" and not noted.hit:
            noted._handler(signal.SIGINT, sys._getframe())  # the signal arriving in this frame

    with pytest.raises(KeyboardInterrupt):
        with CompileInterrupts() as noted:
            gc.callbacks.append(callback)
            try:
                gc.collect()
            finally:
                gc.callbacks.remove(callback)
            assert noted.hit and not ignored  # noted, nothing raised inside the callback
            with pytest.raises(KeyboardInterrupt):
                noted.raise_if_hit()
    with pytest.raises(KeyboardInterrupt):  # outside a callback it raises at once, as Python's own handler
        with CompileInterrupts() as noted:
            noted._handler(signal.SIGINT, sys._getframe())
            pytest.fail("not raised")


def test_ctrl_c_while_compiling_exits_cleanly(tmp_path):
    """Ctrl-C before the first chunk (compile, prefill) has nothing to checkpoint: one line that says
    so and how to start again, exit code 130, no traceback."""
    log = tmp_path / "int.log"
    p = _popen(
        [
            "env=point",
            "preset=cpu_smoke",
            "tensorboard=false",
            f"hydra.run.dir={tmp_path / 'run'}",
            "compile_cache=null",
        ],
        log,
    )  # a cold compile: still compiling when the signal comes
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
    p = _popen(
        [
            "env=point",
            "preset=cpu_smoke",
            "tensorboard=false",
            f"hydra.run.dir={tmp_path / 'run'}",
            "train.eval_every=400000",
            "train.total_env_steps=800000",
        ],
        log,
    )  # one chunk: tens of seconds
    _wait_for(lambda: "compile+prefill" in open(log).read(), p, 300, "the start of training")
    p.send_signal(signal.SIGINT)
    time.sleep(2.5)
    p.send_signal(signal.SIGINT)
    p.wait(timeout=60)
    text = open(log).read()
    assert p.returncode == 130, text[-3000:]
    assert "SIGINT again: stopping at once" in text and "Traceback" not in text, text[-3000:]
    assert text.endswith("\n")
