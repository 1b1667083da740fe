"""Shared test configuration: the session's compilation cache, the shared compiled envs, tiny configs."""

import atexit
import dataclasses
import os
import shutil
import subprocess
import sys
import tempfile
from typing import Any, Callable

import jax
import numpy as np
import pytest

import mjx_push  # sets the CPU XLA flag (mjx_push.xla_flags) before JAX starts
from agents.host import compile as compilation
from mjx_push.wrappers import VecEnv

# One persistent compilation cache per test session (configs/config.yaml compile_cache), fresh and
# removed at exit: the train.py subprocesses and in-process runs that build the same program (the
# smoke presets, resumes, repeated runs) compile it once. Nothing is read from an earlier session or
# the user's cache; JAX keys each entry by program, flags and versions. A test that needs a cold
# compile passes compile_cache=null. Under pytest-xdist the controller, which loads this file first,
# makes the directory and its workers (started with its environment) share it.
_SHARED_CACHE = "MJX_PUSH_TEST_SESSION_CACHE"
if os.environ.get(_SHARED_CACHE):
    SESSION_CACHE = os.environ[_SHARED_CACHE]
else:
    SESSION_CACHE = tempfile.mkdtemp(prefix="mjx_push_test_xla_")
    atexit.register(shutil.rmtree, SESSION_CACHE, ignore_errors=True)
    os.environ[_SHARED_CACHE] = SESSION_CACHE
os.environ["MJX_PUSH_COMPILE_CACHE"] = SESSION_CACHE

compilation.enable_cache(SESSION_CACHE)  # the in-process compiles too

PUSH_VEC_ENVS = 4  # slots in the shared batched push env
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# A program a test jits itself and runs for only a few steps compiles at LLVM optimisation level 0,
# which compiles an MJX step sooner and agrees with XLA's default level to rounding. Programs that run
# many steps (the scripted episodes on push_vec) and the product's own keep their levels.
QUICK_COMPILE = {compilation.OPTION: 0}


def jit_quick(fn, **kw):
    """``jax.jit(fn, **kw)`` compiled at LLVM level 0: for a test's own short-running program."""
    return jax.jit(fn, compiler_options=QUICK_COMPILE, **kw)


@dataclasses.dataclass(frozen=True)
class Compiled:
    """An env with its jitted reset/step, built once per session and shared by every test."""

    env: Any
    reset: Callable
    step: Callable


@pytest.fixture(scope="session")
def push_env():
    """FrankaPush on MJX (the GPU's engine; on the CPU the default is MuJoCo C), single instance."""
    return mjx_push.make_env(mjx_push.EnvConfig(task="push", backend="mjx"))


@pytest.fixture(scope="session")
def push_reset(push_env):
    return jit_quick(push_env.reset)


@pytest.fixture(scope="session")
def push_step(push_env):
    return jit_quick(push_env.step)


@pytest.fixture(scope="session")
def push_vec(push_env):
    """VecEnv over PUSH_VEC_ENVS push slots with jitted reset/step (auto-reset)."""
    vec = VecEnv(push_env, PUSH_VEC_ENVS)
    return Compiled(env=vec, reset=jax.jit(vec.reset), step=jax.jit(vec.step))


def all_finite(tree) -> bool:
    """True if every float leaf of ``tree`` is finite."""
    return all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree.leaves(tree) if np.asarray(x).dtype.kind == "f")


POINT_ENV = dict(task="point", distance_threshold=0.1, episode_length=20, action_scale=0.15)
POINT_TRAIN = dict(
    num_envs=8,
    total_env_steps=6000,
    batch_size=128,
    buffer_size=20000,
    learning_starts=400,
    updates_per_env_step=0.25,
    eval_every=800,
    eval_episodes=64,
)  # the point task learned to >= 90 % with HER (tests/test_train.py)
TINY_TRAIN = dict(
    num_envs=4,
    total_env_steps=80 + 3 * 40,
    batch_size=16,
    buffer_size=400,
    learning_starts=80,
    eval_every=40,
    eval_episodes=4,
)  # three 40-step chunks after an 80-step prefill
TMP_SUFFIX = ".orbax-checkpoint-tmp"  # a checkpoint orbax is still writing


def tiny_point_cfg(algo="sac", train=None, agent=None, **top):
    """The point task with [8] networks and TINY_TRAIN (``train``/``agent`` update them)."""
    from agents.config import build

    return build(
        {
            "env": POINT_ENV,
            "agent": {"algo": algo, "hidden_sizes": [8], **(agent or {})},
            "train": {**TINY_TRAIN, **(train or {})},
            "tensorboard": False,
            **top,
        }
    )


def checkpoint_steps(ck_dir) -> list:
    return sorted(int(n) for n in os.listdir(ck_dir) if n.isdigit()) if os.path.isdir(ck_dir) else []


def unfinished_checkpoints(ck_dir) -> list:
    return [n for n in os.listdir(ck_dir) if TMP_SUFFIX in n] if os.path.isdir(ck_dir) else []


def restore_step(run_dir, cfg, step):
    """(state, host record) of checkpoint ``step`` of a run."""
    from agents.host.program import state_template
    from agents.host.rundir.checkpoint import Checkpointer

    ck = Checkpointer(run_dir, cfg.checkpoint)
    try:
        ck.latest = lambda: step  # restore this step rather than the newest
        return ck.restore(state_template(cfg))
    finally:
        ck.close()


def train_py(*args, timeout=900):
    """``python train.py *args`` on the CPU, output captured."""
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    return subprocess.run(
        [sys.executable, os.path.join(ROOT, "train.py"), *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="session")
def point_smoke_sweep(tmp_path_factory):
    """``python train.py -m algo=ddpg,sac,tqc env=point preset=cpu_smoke``, run once per session: (the
    finished process, its out_dir). Its programs go to the session's compilation cache, so the other
    train.py runs with these settings (mjx-push table2's) start from the cache."""
    out = tmp_path_factory.mktemp("point_smoke_sweep")
    return train_py("-m", "algo=ddpg,sac,tqc", "env=point", "preset=cpu_smoke", f"out_dir={out}"), out
