"""The Warp engine (env.backend=warp, MJX's Warp implementation, here on Warp's CPU device): the same control
steps as MuJoCo C to float32 rounding, for any nesting of vmaps; capacity sized per world; an overflow is a
fault of the step it happened in, never dropped contacts."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mjx_push
from mjx_push.physics import mjx_warp as warp_physics
from mjx_push.physics import resolve_backend

pytestmark = pytest.mark.skipif(not warp_physics.available(), reason="warp-lang is not installed")


@pytest.fixture(scope="module")
def envs():
    return {b: mjx_push.make_env(mjx_push.EnvConfig(task="push", backend=b)) for b in ("warp", "mujoco")}


def _pushes(env, batch, steps, seed):
    """States and actions that move the arm down onto the cube and along it (contacts every step)."""
    s = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(seed), batch))
    cube = s.obs["achieved_goal"]
    ee = s.obs["observation"][:, :3]
    toward = jnp.clip((cube - ee) / 0.05, -1.0, 1.0)
    noise = jax.random.uniform(jax.random.PRNGKey(seed + 1), (steps, batch, 3), minval=-0.3, maxval=0.3)
    return s, jnp.clip(toward[None] + noise, -1.0, 1.0)


def _trajectory(env, s, actions):
    step = jax.jit(jax.vmap(env.step))
    out = []
    for a in actions:
        s = step(s, a)
        out.append(np.asarray(s.obs["observation"]))
    return s, np.array(out)


def test_warp_steps_equal_mujoco_c(envs):
    """Four control steps (160 physics steps) of 3 envs: observations equal to float32 rounding of the state."""
    s0, actions = _pushes(envs["warp"], 3, 4, seed=0)
    sw, ow = _trajectory(envs["warp"], s0, actions)
    sc, oc = _trajectory(envs["mujoco"], s0, actions)
    assert np.abs(ow[-1, :, :3] - ow[0, :, :3]).max() > 0.02  # the arm moved
    np.testing.assert_allclose(ow, oc, atol=2e-4)
    np.testing.assert_allclose(np.asarray(sw.data.qpos), np.asarray(sc.data.qpos), atol=2e-4)
    assert not np.asarray(sw.metrics["physics_overflow"]).any() and not np.asarray(sw.info["nonfinite"]).any()


def test_any_nesting_of_vmaps_is_one_batch_of_worlds(envs):
    """seeds x envs, envs alone and one env unbatched step the same worlds to the same results."""
    env = envs["warp"]
    s, actions = _pushes(env, 4, 1, seed=3)
    flat = jax.jit(jax.vmap(env.step))(s, actions[0]).data.qpos
    nested = jax.jit(jax.vmap(jax.vmap(env.step)))(
        jax.tree.map(lambda x: x.reshape((2, 2) + x.shape[1:]), s), actions[0].reshape(2, 2, 3)
    ).data.qpos
    one = jax.jit(env.step)(jax.tree.map(lambda x: x[1], s), actions[0, 1]).data.qpos
    np.testing.assert_array_equal(np.asarray(nested).reshape(flat.shape), np.asarray(flat))
    np.testing.assert_allclose(np.asarray(one), np.asarray(flat[1]), atol=1e-6)


def test_capacity_is_the_scenes_most_contacts_and_rows(envs):
    physics = warp_physics.WarpPhysics(envs["warp"].mj_model, 1)
    # 4 pairs: cube-floor (plane-box, 4 contacts, condim 6: 10 rows each), fingers-floor (plane-mesh, 4),
    # fingers-cube (mesh-box, 4), hand-cube (capsule-box, 2), condim 3 (4 rows each); weld (6), 7 joint limits
    assert (physics.contacts, physics.rows) == (14, 4 * 10 + 10 * 4 + 6 + 7)


def test_an_overflow_is_a_fault_of_its_step(envs, monkeypatch):
    """With room for one contact per world, a cube resting on the floor (4 contacts) overflows: the step keeps
    the previous state, ends the episode and is counted; nothing is stepped with contacts missing."""
    monkeypatch.setattr(warp_physics, "capacity", lambda m: (1, 93))
    env = mjx_push.make_env(mjx_push.EnvConfig(task="push", backend="warp"))
    s = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
    nxt = jax.jit(jax.vmap(env.step))(s, jnp.ones((2, 3)))
    np.testing.assert_array_equal(np.asarray(nxt.metrics["physics_overflow"]), [1.0, 1.0])
    assert np.asarray(nxt.terminated).all() and np.asarray(nxt.info["nonfinite"]).all()
    np.testing.assert_array_equal(np.asarray(nxt.data.qpos), np.asarray(s.data.qpos))
    assert not np.asarray(jax.jit(jax.vmap(envs["warp"].step))(s, jnp.ones((2, 3))).metrics["physics_overflow"]).any()


def test_auto_picks_warp_on_a_gpu_where_it_imports(monkeypatch):
    cfg = mjx_push.EnvConfig(task="push")
    assert resolve_backend(cfg.backend) == "mujoco"  # JAX on the CPU here
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    assert resolve_backend(cfg.backend) == "warp"
    monkeypatch.setattr(warp_physics, "available", lambda: False)
    assert resolve_backend(cfg.backend) == "mjx"
    monkeypatch.setattr(jax, "default_backend", lambda: "tpu")
    assert resolve_backend(cfg.backend) == "mjx"
    assert resolve_backend("warp") == "warp"


_BUILD_THEN_STEP = """
import sys
import jax, jax.numpy as jnp
import mjx_push
from mjx_push.physics import start_kernel_build
from warp._src import context as wctx

env = mjx_push.make_env(mjx_push.EnvConfig(task=sys.argv[1], backend="warp"))
loaded = lambda: {m.name for m in wctx.user_modules.values() if m.execs}
build = start_kernel_build(env.backend, env.engine_model)
build.wait()
assert build.error is None, build.error
before = loaded()
s = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
jax.block_until_ready(jax.jit(jax.vmap(env.step))(s, jnp.zeros((2, env.action_size))))
print("note:", build.note())
print("built", len(before), "loaded by the step", sorted(loaded() - before))
"""


def test_the_kernel_build_builds_the_modules_the_traced_step_runs(tmp_path):
    """``start_kernel_build`` (the runner starts it before the programs compile) steps one world with MuJoCo Warp
    directly: in a fresh process with an empty Warp kernel cache the traced step afterwards loads no module of
    MuJoCo Warp's it did not build (only MJX's own FFI module), so none is built inside the first program, and the
    build's line for the log names the kernel cache; other engines get none."""
    import os
    import subprocess
    import sys

    from mjx_push.physics import start_kernel_build

    assert start_kernel_build("mjx", None) is None and start_kernel_build("mujoco", object()) is None
    env = dict(os.environ, WARP_CACHE_PATH=str(tmp_path / "warp_cache"))
    out = subprocess.run(
        [sys.executable, "-c", _BUILD_THEN_STEP, "push"], env=env, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr[-3000:]
    line = [l for l in out.stdout.splitlines() if l.startswith("built")][-1]
    built, step_loaded = line.split(" loaded by the step ")
    assert int(built.split()[1]) >= 20, line  # MuJoCo Warp's modules of a push step
    assert step_loaded == "['mujoco.mjx.warp.ffi']", line
    # a build that compiled says so once in the run's log, naming where Warp keeps what it built
    note = [l for l in out.stdout.splitlines() if l.startswith("note:")][-1]
    assert "built MuJoCo Warp's kernels in" in note and str(tmp_path / "warp_cache") in note, note
