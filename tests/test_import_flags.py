"""``import mjx_push`` puts the CPU XLA flag in effect by itself, or warns where JAX started first."""

import os
import subprocess
import sys
import textwrap

import pytest

import mjx_push.xla_flags

FLAG = mjx_push.xla_flags.CPU_FLAGS[0]
pytestmark = pytest.mark.skipif(not mjx_push.xla_flags.supported(), reason="this jaxlib has no such flag")


def _run(code: str, **extra_env) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env.update(JAX_PLATFORMS="cpu", **extra_env)
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env, timeout=300
    )


def test_import_alone_sets_the_flag():
    r = _run("""
        import os, mjx_push, jax
        jax.numpy.zeros(1).block_until_ready()
        print(os.environ["XLA_FLAGS"])
    """)
    assert r.returncode == 0, r.stderr
    assert FLAG in r.stdout.split()
    assert "mjx_push: JAX started" not in r.stderr


def test_import_after_jax_started_warns_once():
    r = _run("""
        import jax
        jax.numpy.zeros(1).block_until_ready()
        import mjx_push
    """)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("mjx_push: JAX started on the CPU before mjx_push was imported") == 1, r.stderr
    assert FLAG in r.stderr


def test_readme_gym_snippet_runs_at_full_speed():
    """The README's Gymnasium snippet, as written (no configure call), steps 4 envs 20 times quickly. Its
    step is the session's push_vec step, so it is read from the session's compilation cache when that ran."""
    r = _run(
        """
        import time
        from mjx_push import EnvConfig
        from mjx_push.interop.gym_env import MJXVectorEnv
        env = MJXVectorEnv(num_envs=4, env_cfg=EnvConfig())
        obs, info = env.reset(seed=0)
        env.step(env.action_space.sample())  # compile
        t = time.perf_counter()
        for _ in range(20):
            env.step(env.action_space.sample())
        print("SECONDS", time.perf_counter() - t)
    """,
        JAX_COMPILATION_CACHE_DIR=os.environ["MJX_PUSH_COMPILE_CACHE"],
    )
    assert r.returncode == 0, r.stderr
    seconds = float(r.stdout.split("SECONDS")[1])
    assert seconds < 10.0, seconds  # fast dynamics: 19 s without the flag, 0.08 s with it (2-core CPU)
