"""A run whose files cannot be written (a full disk, a read-only directory) stops with one line naming
the file and exit code 2, and keeps its last complete checkpoint, from which resume=auto continues
(docs/RELIABILITY.md). The writes fail in the kernel: on /dev/full (always ENOSPC), on a small tmpfs
that fills up, and on a checkpoint directory remounted read-only (the last two need mount, i.e. root)."""

import contextlib
import json
import os
import re
import subprocess
import sys
import time

import pytest
from conftest import ROOT, all_finite, restore_step, train_py, unfinished_checkpoints

from agents.host.rundir.checkpoint import last_complete
from agents.host.rundir.config import load_run_config
from agents.host.rundir.files import RunWriteError
from agents.host.rundir.metrics import RunLogger, read_metrics, tee

N_CHUNKS = 10
ARGS = [
    "algo=sac",
    "env=point",
    "agent.hidden_sizes=[8]",
    "train.num_envs=4",
    f"train.total_env_steps={80 + 40 * N_CHUNKS}",
    "train.batch_size=16",
    "train.buffer_size=400",
    "train.learning_starts=80",
    "train.eval_every=40",
    "train.eval_episodes=4",
    "checkpoint.every_chunks=1",
    "checkpoint.keep=3",
    "resume=auto",
]
FULL = "/dev/full"
needs_dev_full = pytest.mark.skipif(not os.path.exists(FULL), reason="no /dev/full (Linux's always-full device)")


@needs_dev_full
def test_a_write_to_a_full_disk_is_one_error_naming_the_file(tmp_path):
    os.symlink(FULL, tmp_path / "metrics.jsonl")
    log = RunLogger(str(tmp_path), tensorboard=False)
    with pytest.raises(RunWriteError) as e:
        log.write({"chunk": 1, "env_steps": 40, "eval_success_mean": 0.5})
    assert str(e.value) == f"cannot write {tmp_path / 'metrics.jsonl'}: No space left on device"
    log.close()

    os.symlink(FULL, tmp_path / "train.log")  # the tee: told once, then the console alone
    out = tmp_path / "console.txt"
    with open(out, "w") as console, pytest.raises(RunWriteError, match="train.log: No space left on device"):
        with tee(console, str(tmp_path / "train.log")) as stream:
            print("first", file=stream, flush=True)
    with open(out, "w") as console, tee(console, str(tmp_path / "train.log")) as stream:
        with pytest.raises(RunWriteError):
            print("first", file=stream, flush=True)
        print("second", file=stream, flush=True)
    assert open(out).read() == "first\nsecond\n"


STARTED = []  # the test's train.py processes, killed at its end (before its filesystem is unmounted)


def _start(run_dir, log):
    STARTED.append(
        subprocess.Popen(
            [sys.executable, os.path.join(ROOT, "train.py"), *ARGS, f"hydra.run.dir={run_dir}"],
            cwd=ROOT,
            env={**os.environ, "JAX_PLATFORMS": "cpu"},
            stdout=open(log, "w"),
            stderr=subprocess.PIPE,
            text=True,
        )
    )
    return STARTED[-1]


def _kill_started():
    while STARTED:
        p = STARTED.pop()
        if p.poll() is None:
            p.kill()
            p.wait()


@pytest.fixture(autouse=True)
def _end_started():
    yield
    _kill_started()


def _fault_after(p, ck_dir, step: int, fault):
    """``fault()`` once checkpoint ``step`` (or a later one) is complete; then the run's stderr."""
    deadline = time.time() + 400
    while (last_complete(ck_dir) or 0) < step:
        assert p.poll() is None, f"the run ended (exit {p.returncode}) before checkpoint {step}: {p.stderr.read()}"
        assert time.time() < deadline, "no checkpoint in time"
        time.sleep(0.005)
    fault()
    return p.communicate(timeout=300)[1]


def _check_stopped(p, stderr, run_dir, path_pattern, reason):
    """The one line (naming the file, the reason and the last complete checkpoint) and exit code 2; that
    checkpoint restores, finite. Returns its step."""
    ck_dir = os.path.join(run_dir, "checkpoints")
    assert p.returncode == 2, stderr
    m = re.fullmatch(
        rf"error: cannot write ({path_pattern}): {reason}; the run stops here; its last complete "
        rf"checkpoint, after chunk (\d+) \({re.escape(ck_dir)}/\d+\), is kept, and resume={re.escape(run_dir)} "
        rf"continues from it once the directory can be written again\n",
        stderr,
    )
    assert m, stderr
    step = int(m.group(2))
    assert step == last_complete(ck_dir) and 2 <= step < N_CHUNKS, (step, os.listdir(ck_dir))
    state, meta = restore_step(run_dir, load_run_config(run_dir), step)
    assert meta["chunk"] == step and all_finite(state)
    return step


def _finish(run_dir, log, resumed_at: int):
    """resume=auto continues from checkpoint ``resumed_at`` and completes the run: each chunk's record once."""
    p = _start(run_dir, log)
    stderr = p.communicate(timeout=600)[1]
    text = open(log).read()
    assert p.returncode == 0, text + stderr
    assert f"resumed {run_dir} from the checkpoint after chunk {resumed_at}" in text
    assert [r["chunk"] for r in read_metrics(run_dir)] == list(range(1, N_CHUNKS + 1))
    assert json.load(open(os.path.join(run_dir, "summary.json")))["complete"]
    assert not unfinished_checkpoints(os.path.join(run_dir, "checkpoints"))


@needs_dev_full
def test_a_full_disk_mid_run_stops_it_in_one_line_and_resume_auto_continues(tmp_path):
    """metrics.jsonl is replaced, atomically, by /dev/full once checkpoint 2 is complete (its content kept
    aside, through a hard link): the next record's write fails with ENOSPC."""
    run_dir = str(tmp_path / "run")
    metrics = os.path.join(run_dir, "metrics.jsonl")

    def disk_full():
        os.link(metrics, metrics + ".kept")
        os.symlink(FULL, metrics + ".full")
        os.replace(metrics + ".full", metrics)

    p = _start(run_dir, tmp_path / "a.log")
    stderr = _fault_after(p, os.path.join(run_dir, "checkpoints"), 2, disk_full)
    step = _check_stopped(p, stderr, run_dir, re.escape(metrics), "No space left on device")
    os.replace(metrics + ".kept", metrics)  # the disk has room again
    _finish(run_dir, tmp_path / "b.log", step)


def _mount(path, *options):
    """``mount <options> <path>``, retried while the kernel says a file there is open for writing (EBUSY);
    pytest.skip where this process may not mount."""
    deadline = time.time() + 60
    while True:
        p = subprocess.run(["mount", *options, path], capture_output=True, text=True)
        if p.returncode == 0:
            return
        if "busy" not in p.stderr or time.time() > deadline:
            pytest.skip(f"cannot mount here (root with CAP_SYS_ADMIN is needed): {p.stderr.strip()}")
        time.sleep(0.002)


@contextlib.contextmanager
def _mounted(path, *options):
    """``path`` mounted inside the block."""
    _mount(path, *options)
    try:
        yield
    finally:
        _kill_started()  # a process that failed the test may still have files open there
        subprocess.run(["umount", path], check=True)


needs_mount = pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0, reason="mount needs root")


@needs_mount
def test_a_checkpoint_that_does_not_fit_or_a_read_only_one_is_one_error_and_the_last_one_restores(tmp_path):
    """Checkpointer on a 1 MiB tmpfs: a state of 1.6 MB of random floats does not fit (ENOSPC, found by the
    asynchronous write), and after a remount read-only a small one cannot be written either (EROFS)."""
    import numpy as np

    from agents.config import CheckpointConfig
    from agents.host.rundir.checkpoint import Checkpointer

    fs, cfg = str(tmp_path / "fs"), CheckpointConfig(every_chunks=1, keep=3)
    os.makedirs(fs)
    small = {"x": np.arange(1000, dtype=np.float32)}
    with _mounted(fs, "-t", "tmpfs", "-o", "size=1m", "tmpfs"):
        ck = Checkpointer(fs, cfg)
        ck.save(1, small, {"chunk": 1})
        ck.wait()
        with pytest.raises(RunWriteError) as e:
            ck.save(2, {"x": np.random.default_rng(0).random(400_000).astype(np.float32)}, {"chunk": 2})
            ck.wait()
        assert str(e.value) == f"cannot write {fs}/checkpoints/2: No space left on device"
        ck.close(quiet=True)
        assert last_complete(os.path.join(fs, "checkpoints")) == 1
        ck = Checkpointer(fs, cfg)  # removes what the failed write left
        state, meta = ck.restore(small)
        assert meta == {"chunk": 1} and np.array_equal(state["x"], small["x"])
        ck.close()
        _mount(fs, "-o", "remount,ro")
        ck = Checkpointer(fs, cfg)
        with pytest.raises(RunWriteError) as e:
            ck.save(3, small, {"chunk": 3})
            ck.wait()
        assert str(e.value) == f"cannot write {fs}/checkpoints/3: Read-only file system"
        ck.close(quiet=True)
        assert last_complete(os.path.join(fs, "checkpoints")) == 1


@needs_mount
def test_a_run_directory_on_a_read_only_filesystem_is_one_line(tmp_path):
    fs = str(tmp_path / "fs")
    os.makedirs(fs)
    with _mounted(fs, "-t", "tmpfs", "-o", "size=1m,ro", "tmpfs"):
        p = train_py(*ARGS, f"hydra.run.dir={fs}/run", timeout=120)
    assert p.returncode == 2 and p.stderr == f"error: {fs}/run: Read-only file system\n", p.stderr


@pytest.mark.slow
@needs_mount
def test_a_small_filesystem_that_fills_up_then_a_read_only_checkpoint_directory(tmp_path):
    """The run directory on an 8 MiB tmpfs. First the filesystem fills up (a file written until ENOSPC) once
    checkpoint 2 is complete; resume=auto continues once that file is gone. Then, two checkpoints later,
    the checkpoint directory is remounted read-only (EROFS: root included); resume=auto finishes the run."""
    fs = str(tmp_path / "fs")
    os.makedirs(fs)
    with _mounted(fs, "-t", "tmpfs", "-o", "size=8m", "tmpfs"):
        run_dir = os.path.join(fs, "run")
        ck_dir = os.path.join(run_dir, "checkpoints")
        filler = os.path.join(fs, "filler")

        def fill():
            with contextlib.suppress(OSError), open(filler, "wb", buffering=0) as f:
                while True:
                    f.write(b"\0" * 65536)

        p = _start(run_dir, tmp_path / "a.log")
        stderr = _fault_after(p, ck_dir, 2, fill)
        first = _check_stopped(p, stderr, run_dir, re.escape(run_dir) + r"/\S+", "No space left on device")
        os.remove(filler)

        p = _start(run_dir, tmp_path / "b.log")
        with contextlib.ExitStack() as stack:

            def read_only():
                stack.enter_context(_mounted(ck_dir, "--bind", ck_dir))
                _mount(ck_dir, "-o", "remount,bind,ro")

            stderr = _fault_after(p, ck_dir, first + 2, read_only)
            second = _check_stopped(p, stderr, run_dir, re.escape(ck_dir) + r"/\d+", "Read-only file system")
        assert second >= first + 2
        _finish(run_dir, tmp_path / "c.log", second)
