"""The MuJoCo C backend (env.backend=mujoco): the same trajectories as plain sequential MuJoCo C, for
any batch shape and thread split. Its agreement with MJX is in test_fidelity."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import mjx_push
from mjx_push.physics.mujoco_c import CPhysics


@pytest.fixture(scope="module")
def c_env():
    return mjx_push.make_env(mjx_push.EnvConfig(task="push", backend="mujoco"))


def _sequential_c(env, state0, mocap_targets, i):
    """Env ``i``'s qpos after each control step, stepped by one MjData from the batch's start state."""
    m, d = env.mj_model, mujoco.MjData(env.mj_model)
    for k in ("qpos", "qvel", "ctrl", "mocap_pos", "mocap_quat", "qacc_warmstart"):
        getattr(d, k)[:] = np.asarray(getattr(state0.data, k)[i])
    out = []
    for target in mocap_targets:
        d.mocap_pos[:] = target[i]
        mujoco.mj_step(m, d, nstep=env.n_substeps)
        out.append(d.qpos.copy())
        d.qpos[:] = d.qpos.astype(np.float32)  # the env's Data holds float32 between control steps
        d.qvel[:] = d.qvel.astype(np.float32)
        d.qacc_warmstart[:] = d.qacc_warmstart.astype(np.float32)
    return np.array(out)


def test_batched_steps_equal_sequential_mujoco_c(c_env):
    batch, steps = 5, 4
    s = jax.jit(jax.vmap(c_env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    s0 = s
    step = jax.jit(jax.vmap(c_env.step))
    actions = jax.random.uniform(jax.random.PRNGKey(1), (steps, batch, 3), minval=-1.0, maxval=1.0)
    qpos, targets = [], []
    for a in actions:
        s = step(s, a)
        qpos.append(np.asarray(s.data.qpos))
        targets.append(np.asarray(s.data.mocap_pos))
    qpos = np.array(qpos)
    assert np.abs(qpos[-1, :, :7] - qpos[0, :, :7]).max() > 0.01  # the arm moved
    for i in range(batch):
        np.testing.assert_allclose(qpos[:, i], _sequential_c(c_env, s0, targets, i), atol=2e-6)
    # the observation is read from the forward-pass fields the callback returns
    np.testing.assert_allclose(np.asarray(s.obs["observation"][:, :3]), np.asarray(jax.vmap(c_env.ee_pos)(s.data)))


def test_any_batch_shape_and_thread_split(c_env):
    """Nested vmaps (seeds x envs) and 1 or 3 threads give the same result as one env at a time."""
    keys = jax.random.split(jax.random.PRNGKey(2), 6)
    s = jax.vmap(c_env.reset)(keys)
    data = jax.vmap(c_env.set_target)(s.data, jax.vmap(c_env.ee_pos)(s.data) + jnp.array([0.03, -0.02, -0.1]))
    one = [jax.jit(c_env.physics)(jax.tree.map(lambda x: x[i], data)).qpos for i in range(6)]
    nested = jax.jit(jax.vmap(jax.vmap(c_env.physics)))(jax.tree.map(lambda x: x.reshape((2, 3) + x.shape[1:]), data))
    np.testing.assert_array_equal(np.asarray(nested.qpos).reshape(6, -1), np.array(one))
    for threads in (1, 3):
        phys = CPhysics(c_env.mj_model, c_env.n_substeps, threads=threads)
        np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(phys))(data).qpos), np.array(one))


def test_scripted_pushes_succeed(c_env):
    """32 episodes of the scripted pusher at 3 cm per step (the report env: 100 %; MJX: 100 %)."""
    from mjx_push.tools import fidelity
    from mjx_push.tools.scripted import scripted_push

    ep = fidelity.episodes(
        c_env, lambda obs, key: scripted_push(obs, 0.03, c_env.cfg.action_scale), 32, jax.random.PRNGKey(3)
    )
    assert ep["success"].mean() >= 0.9, ep["success"].mean()
    assert ep["cube_speed"].mean() < 0.02  # steps end at rest, as in the report env


def test_bad_backend_is_named():
    with pytest.raises(
        ValueError, match=r"env.backend='bullet' is not allowed; choose one of \('auto', 'mjx', 'warp', 'mujoco'\)"
    ):
        mjx_push.EnvConfig(backend="bullet")


def test_refused_off_the_cpu(monkeypatch, c_env):
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    with pytest.raises(ValueError, match="needs JAX on the CPU"):
        CPhysics(c_env.mj_model, 1)


def test_a_diverged_state_is_reported_nonfinite(c_env):
    """MuJoCo C resets a diverged state silently; the backend returns NaN instead, so the env's guard
    keeps the previous state and ends the episode, as with MJX."""
    s = jax.jit(c_env.reset)(jax.random.PRNGKey(4))
    bad = s.replace(data=s.data.replace(qvel=s.data.qvel.at[3].set(1e12)))
    out = jax.jit(c_env.step)(bad, jnp.zeros(3))
    assert bool(out.info["nonfinite"]) and bool(out.terminated) and float(out.reward) == 0.0
    np.testing.assert_array_equal(np.asarray(out.data.qpos), np.asarray(bad.data.qpos))
