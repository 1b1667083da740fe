"""The engine contract (mjx_push/physics/contract.py): every engine writes back each field a task may read, equal to
MJX-JAX's after pushing control steps; a task that reads a field no engine keeps current fails where it reads it;
the engines read nothing but their declared inputs."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mjx_push
from mjx_push.physics import mjx_warp
from mjx_push.physics.contract import CURRENT, READABLE, STATE_IN, ContractError, Current
from mjx_push.tasks.push import PushEnv
from mjx_push.tools.scripted import scripted_push

ENGINES = ["mujoco"] + (["warp"] if mjx_warp.available() else [])
# each field's bound against MJX-JAX over one control period (40 physics steps) of a free move: float32 against
# MuJoCo C's float64, the servo-held arm's joints integrated apart by a few 1e-3 (measured: 3x below each bound)
ATOL = {"qpos": 6e-3, "qvel": 1e-2, "cvel": 1e-2, "xquat": 6e-3, "xmat": 1e-2, "geom_xmat": 1e-2, "site_xmat": 2e-4}
ATOL.update(site_xpos=1e-4, xpos=1e-3, xipos=1e-3, geom_xpos=1e-3, subtree_com=1e-3, qacc_warmstart=1.0, time=1e-5)


@pytest.fixture(scope="module")
def envs():
    return {b: mjx_push.make_env(mjx_push.EnvConfig(task="push", backend=b)) for b in ENGINES}


@pytest.fixture(scope="module")
def pushing(push_env, envs):
    """192 states (8 envs x 24 control steps of the scripted pusher on MuJoCo C: reaching, pushing, re-aligning),
    each with its next mocap target set, and MJX-JAX's control step from each."""
    env = envs["mujoco"]
    s = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(7), 8))
    step = jax.jit(jax.vmap(env.step))
    datas = []
    for _ in range(24):
        a = scripted_push(s.obs, 0.03, env.cfg.action_scale)
        target = s.obs["observation"][:, :3] + env.cfg.action_scale * a
        datas.append(jax.vmap(env.set_target)(s.data, target.at[:, 2].set(jnp.maximum(target[:, 2], 0.0))))
        s = step(s, a)
    data = jax.tree.map(lambda *x: jnp.concatenate(x), *datas)
    return data, jax.jit(jax.vmap(push_env.physics))(data)


def _free_moves(env, data, nxt):
    """The states whose step keeps the ee 6 cm or more from the cube, before and after (no contact with it: the
    engines' physics agree there)."""

    def apart(d):
        return jnp.linalg.norm(env.ee_pos(d) - env.object_state(d)[0])

    return np.asarray((jax.vmap(apart)(data) > 0.06) & (jax.vmap(apart)(nxt) > 0.06))


@pytest.mark.parametrize("backend", ENGINES)
def test_every_engine_writes_each_readable_field_as_mjx(backend, push_env, envs, pushing):
    """After pushing steps, on the free moves: every READABLE field equal to MJX-JAX's within its bound, far below
    what the step changes (a field left stale would differ by the whole change)."""
    data, ref = pushing
    env = envs[backend]
    ours = jax.jit(jax.vmap(env.physics))(data)
    free = _free_moves(push_env, data, ref)
    assert 60 <= free.sum() < len(free)  # free moves, and pushes in between
    massive = push_env.mj_model.body_subtreemass > 0  # a massless subtree's com: xipos in MuJoCo C and MJX, 0 in Warp
    for name in sorted(READABLE):
        a, b, x = (np.asarray(getattr(d, name))[free] for d in (ours, ref, data))
        if name == "subtree_com":
            a, b, x = a[:, massive], b[:, massive], x[:, massive]
        if name in ATOL:
            assert np.abs(b - x).max() > 5 * ATOL[name], f"the step does not change Data.{name}"
        np.testing.assert_allclose(a, b, atol=ATOL.get(name, 0.0), rtol=0, err_msg=f"{backend}: Data.{name}")


@pytest.mark.parametrize("backend", ENGINES)
def test_an_engine_reads_only_its_inputs(backend, envs, pushing):
    """Every field outside STATE_IN set to NaN on the way in: the step's CURRENT fields are the same."""
    pushing = pushing[0]
    env = envs[backend]
    poisoned = pushing.replace(
        **{
            k: jnp.full_like(getattr(pushing, k), jnp.nan)
            for k in type(pushing).__dataclass_fields__
            if k not in STATE_IN and k != "_impl" and jnp.issubdtype(getattr(pushing, k).dtype, jnp.floating)
        }
    )
    assert np.isnan(np.asarray(poisoned.sensordata if poisoned.sensordata.size else poisoned.cvel)).all()
    run = jax.jit(jax.vmap(env.physics))
    clean, dirty = run(pushing), run(poisoned)
    for name in CURRENT:
        np.testing.assert_array_equal(np.asarray(getattr(dirty, name)), np.asarray(getattr(clean, name)), err_msg=name)


def test_a_task_reading_a_field_no_engine_keeps_is_an_error():
    class TouchPush(PushEnv):
        def robot_obs(self, data):
            return super().robot_obs(data) + [data.sensordata[:1]]

    with pytest.raises(ContractError, match="Data.sensordata is not kept current by every engine"):
        TouchPush(mjx_push.EnvConfig(task="push", backend="mujoco")).observation_size


def test_the_view_is_read_only(pushing):
    pushing = pushing[0]
    view = Current(pushing)
    assert view.qpos is pushing.qpos and Current(view).qpos is pushing.qpos
    with pytest.raises(ContractError, match="read-only"):
        view.qpos = pushing.qpos
    with pytest.raises(ContractError, match="efc_force"):
        view.efc_force
