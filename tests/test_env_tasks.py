"""FrankaSlide and FrankaPickAndPlace: models on either dynamics, shapes, sampling, reward, reach guard, scripted
policies.

Both tasks run on the Franka base (mjx_push.tasks.franka.FrankaEnv with a TaskSpec). Their defaults are the report
env's tasks on the report dynamics (0.5 s and 0.32 s control steps: 125 and 80 physics steps); the compiled
fixtures run the fast dynamics (4 physics steps), whose scripted policies below are designed on it, on tiny
batches, once per task (module-scoped).
"""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from _scripted import goal_line_frame
from conftest import jit_quick

import mjx_push
from mjx_push.config import EnvConfig
from mjx_push.tasks import pick_and_place as pnp_mod
from mjx_push.tasks.pick_and_place import PICK_AND_PLACE, PickAndPlaceEnv, add_gripper
from mjx_push.tasks.push import PUSH
from mjx_push.tasks.scene import REACH_R_MAX, REACH_Z_MAX, build_model, resolve_dynamics
from mjx_push.tasks.slide import SLIDE
from mjx_push.wrappers import VecEnv

N_SLOTS = 4


class _Compiled:
    """One compile per task: the batched reset/step every test below goes through."""

    def __init__(self, env, n=N_SLOTS):
        self.env = env
        self.vec = VecEnv(env, n)
        self.vreset = jit_quick(self.vec.reset)
        self.vstep = jit_quick(self.vec.step)


@pytest.fixture(scope="module")
def slide():
    return _Compiled(mjx_push.make_env(EnvConfig(task="slide", backend="mjx", dynamics="fast")))


@pytest.fixture(scope="module")
def pnp_env():
    """Pick-and-place on the fast dynamics (reset and eager checks only)."""
    return PickAndPlaceEnv(EnvConfig(backend="mjx", dynamics="fast"))


@pytest.fixture(scope="module")
def pnp():
    """Pick-and-place compiled once, without termination on success: every episode runs its 50
    steps, so a scripted episode only counts if the cube is still held at the goal at the end."""
    return _Compiled(PickAndPlaceEnv(EnvConfig(terminate_on_success=False, backend="mjx", dynamics="fast")))


def _play(c, policy, episodes_per_slot, seed):
    """Each slot plays its first ``episodes_per_slot`` episodes (auto-reset); returns (successes, episodes)."""
    s = c.vreset(jax.random.PRNGKey(seed))
    n = c.vec.num_envs
    done = np.zeros(n, int)
    wins = np.zeros(n, int)
    policy = jax.jit(policy)
    for _ in range(episodes_per_slot * c.env.episode_length):
        s = c.vstep(s, policy(s.obs))
        ended = np.asarray(s.terminated | s.truncated)
        counted = ended & (done < episodes_per_slot)
        wins += counted & np.asarray(s.info["is_success"])
        assert not np.any(np.asarray(s.info["nonfinite"]))
        done += ended
        if np.all(done >= episodes_per_slot):
            break
    assert np.all(done >= episodes_per_slot)
    return int(wins.sum()), n * episodes_per_slot


# ---------------------------------------------------------------- config / dispatch / models
def test_make_env_dispatch_and_bad_task():
    with pytest.raises(
        ValueError,
        match=r"env.task='lift' is not allowed; choose one of \('push', 'slide', 'pick_and_place', 'point'\)",
    ):
        EnvConfig(task="lift")
    env = mjx_push.make_env(EnvConfig(task="pick_and_place"))
    assert isinstance(env, PickAndPlaceEnv) and env.task is PICK_AND_PLACE
    assert (env.observation_size, env.action_size) == (19, 4)
    fast = mjx_push.make_env(EnvConfig(task="pick_and_place", dynamics="fast"))
    assert fast.task is PICK_AND_PLACE.fast and (fast.observation_size, fast.action_size) == (19, 4)


def test_report_env_tasks_on_the_report_dynamics():
    """The defaults are the report env's slide and pick-and-place on push's servo-held arm: their control periods,
    objects, contacts and fingers, no reach guard (docs/ENV.md)."""
    slide = mjx_push.make_env(EnvConfig(task="slide", backend="mujoco"))
    pnp = mjx_push.make_env(EnvConfig(task="pick_and_place", backend="mujoco"))
    push = mjx_push.make_env(EnvConfig(backend="mujoco"))
    for env, dt, n in ((slide, 0.5, 250), (pnp, 0.32, 80), (push, 0.32, 40)):
        assert env.dynamics.name == "report" and (env.n_substeps, env.task.reach_r_max) == (n, None)
        assert np.isclose(env.dt, dt) and env.mj_model.nu >= 7  # the arm's servos
    assert resolve_dynamics(EnvConfig(n_substeps=50), SLIDE)[1:] == (0.002, 50)  # a setting overrides the task's step
    # slide and pick-and-place step the arm as the report env does there: Euler, each servo's kv in its actuator
    for env in (slide, pnp):
        m, kp = env.mj_model, env.mj_model.actuator_gainprm[:7, 0]
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER and np.allclose(m.dof_damping[:7], 1.0)
        np.testing.assert_allclose(m.actuator_biasprm[:7, 2], -kp / 10)
    m = push.mj_model  # push's report env: implicitfast, the kv in the joints' damping (docs/ENV.md)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and np.all(m.actuator_biasprm[:7, 2] == 0)
    np.testing.assert_allclose(m.dof_damping[:7], 1 + m.actuator_gainprm[:7, 0] / 10)
    # slide: the report env's cylinder puck and floor contact, collided with MuJoCo 2.3.3's MPR, on MuJoCo C; MJX's
    # engines step a prism with condim 4 in its place, in the same Data layout
    m, mx = slide.mj_model, slide.mjx_model
    assert m.geom("object").type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER and m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_NATIVECCD and slide.engine_model is m
    assert mx.geom("object").type[0] == mujoco.mjtGeom.mjGEOM_MESH and (mx.nq, mx.nv, mx.ngeom) == (m.nq, m.nv, m.ngeom)
    assert not mx.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_NATIVECCD
    for model, condim in ((m, 6), (mx, 4)):
        (floor,) = [
            i
            for i in range(model.npair)
            if model.pair_geom2[i] == model.geom("object").id and model.geom(model.pair_geom1[i]).name == "floor"
        ]
        assert model.pair_dim[floor] == condim and np.allclose(model.pair_solimp[floor, :3], [0.0, 0.95, 0.001])
        assert np.isclose(model.pair_friction[floor, 0], 0.04) and model.dof_damping[slide._obj_vadr] == 0.0
    assert mjx_push.make_env(EnvConfig(task="slide", backend="mjx")).engine_model.geom("object").type[0] == 7
    assert pnp.mjx_model is pnp.mj_model and push.mjx_model is push.mj_model  # no stand-in where MJX collides all
    m = pnp.mj_model
    assert np.isclose(m.body("object").mass[0], 0.1)
    for side in ("left", "right"):
        a = m.actuator(f"finger_{side}").id
        assert np.isclose(m.actuator_gainprm[a, 0], 500.0) and np.allclose(m.actuator_forcerange[a], [-120, 120])
        assert np.isclose(m.dof_armature[m.jnt_dofadr[m.joint(f"finger_{side}").id]], 0.1)
        assert m.body_gravcomp[m.body(f"finger_{side}").id] == 0.0
    pairs = [{m.geom(m.pair_geom1[i]).name, m.geom(m.pair_geom2[i]).name} for i in range(m.npair)]
    assert {"pad_left", "floor"} in pairs and {"pad_right", "floor"} in pairs


def test_task_models_share_push_scene():
    """Slide / pick-and-place are push.xml with the object, floor friction, cone and fingers edited (fast)."""
    cfg = EnvConfig(dynamics="fast")
    push = build_model(EnvConfig(), PUSH)  # the report weld
    slide = build_model(cfg, SLIDE)
    pnp = build_model(cfg, PICK_AND_PLACE, add_gripper)
    for m in (slide, pnp):  # the arm is the same in all three
        for name in ("link1", "link4", "link7", "hand"):
            np.testing.assert_allclose(m.body(name).pos, push.body(name).pos)
            np.testing.assert_allclose(m.body(name).mass, push.body(name).mass)
    g = slide.geom("object")
    assert g.type[0] == 5 and np.allclose(g.size[:2], [0.03, 0.03]) and np.isclose(slide.body("object").mass[0], 1.0)
    fl = [i for i in range(slide.npair) if slide.geom(slide.pair_geom1[i]).name == "floor"]
    assert len(fl) == 1 and np.isclose(slide.pair_friction[fl[0], 0], 0.04)
    assert slide.opt.cone == 1 and push.opt.cone == 0  # elliptic for slide only
    assert slide.nu == 0 and slide.nq == push.nq
    # gripper: two slide fingers with position actuators, pads paired with the cube, no locked finger
    assert pnp.nu == 2 and pnp.nq == push.nq + 2
    assert {pnp.geom(pnp.pair_geom1[i]).name for i in range(pnp.npair)} == {
        "pad_left",
        "pad_right",
        "floor",
        "hand_col",
    }
    for side in ("left", "right"):
        j = pnp.joint(f"finger_{side}").id
        np.testing.assert_allclose(pnp.jnt_range[j], [0.0, pnp_mod.FINGER_MAX])
        assert np.isclose(pnp.dof_armature[pnp.jnt_dofadr[j]], 5.0)  # heavy, stiff fingers (docs/ENV.md)
        a = pnp.actuator(f"finger_{side}").id
        assert np.isclose(pnp.actuator_gainprm[a, 0], 10000.0) and np.allclose(pnp.actuator_forcerange[a], [-300, 300])
    assert np.isclose(pnp.body("object").mass[0], 1.0)  # the same 1 kg cube as push
    # weld damping ratio: 0.8 for pick-and-place, 0.6 for slide (fast dynamics); push: the report weld (0.02, 1)
    assert np.allclose(pnp.eq_solref[0], [0.02, 0.8])
    assert np.allclose(push.eq_solref[0], [0.02, 1.0]) and np.allclose(
        slide.eq_solref[0], [0.02, 0.6]
    )  # report weld; fast 0.6


# ---------------------------------------------------------------- shapes / sampling
def test_slide_sizes_and_shapes_under_jit(slide):
    env = slide.env
    assert (env.observation_size, env.goal_size, env.action_size, env.episode_length) == (18, 3, 3, 50)
    s0 = slide.vreset(jax.random.PRNGKey(1))
    s1 = slide.vstep(s0, jnp.full((N_SLOTS, 3), 0.3, jnp.float32))  # float32 as every caller: no weak-typed recompile
    for s in (s0, s1):
        assert s.obs["observation"].shape == (N_SLOTS, 18) and s.obs["observation"].dtype == jnp.float32
        for k in ("achieved_goal", "desired_goal"):
            assert s.obs[k].shape == (N_SLOTS, 3) and s.obs[k].dtype == jnp.float32
        assert s.reward.shape == (N_SLOTS,) and s.reward.dtype == jnp.float32
        assert s.terminated.dtype == jnp.bool_ and s.truncated.dtype == jnp.bool_ and s.step.dtype == jnp.int32
    assert jax.tree.structure(s0) == jax.tree.structure(s1)
    assert np.all(np.asarray(s1.step) == 1) and not np.any(np.asarray(s1.info["nonfinite"]))
    np.testing.assert_allclose(np.asarray(s1.obs["observation"][:, 6:9]), np.asarray(s1.obs["achieved_goal"]))
    moved = np.asarray(s1.obs["observation"][:, :3] - s0.obs["observation"][:, :3])
    np.testing.assert_allclose(moved, 0.05 * 0.3, atol=0.005)  # the ee tracks as in push


def test_pick_and_place_shapes(pnp_env):
    assert (pnp_env.observation_size, pnp_env.goal_size, pnp_env.action_size) == (19, 3, 4)
    s = jax.jit(pnp_env.reset)(jax.random.PRNGKey(1))
    assert s.obs["observation"].shape == (19,) and s.obs["observation"].dtype == jnp.float32
    np.testing.assert_allclose(float(s.obs["observation"][6]), 0.0, atol=1e-6)  # fingers start closed
    np.testing.assert_allclose(np.asarray(s.obs["observation"][7:10]), np.asarray(s.obs["achieved_goal"]))
    assert s.data.ctrl.shape == (2,)


@pytest.mark.parametrize("which", ["slide", "pick_and_place"])
def test_wrong_action_shape_names_expected(request, slide, pnp_env, which):
    env = slide.env if which == "slide" else pnp_env
    n = env.action_size
    s = env.reset(jax.random.PRNGKey(0))  # eager: the shape check runs before any tracing
    for bad in (n - 1, n + 1):
        with pytest.raises(ValueError, match=rf"expected \(action_size,\) = \({n},\)"):
            env.step(s, jnp.zeros(bad))
    if which == "slide":
        with pytest.raises(ValueError, match=rf"expected \(num_envs, action_size\) = \({N_SLOTS}, 3\)"):
            slide.vec.step(slide.vreset(jax.random.PRNGKey(0)), jnp.zeros((N_SLOTS, 4)))


def test_slide_sampling_ranges(slide):
    reset = jax.jit(jax.vmap(slide.env.reset))
    s = reset(jax.random.split(jax.random.PRNGKey(2), 256))
    obj, goal = np.asarray(s.obs["achieved_goal"]), np.asarray(s.obs["desired_goal"])
    assert np.all((obj[:, 0] >= 0.45) & (obj[:, 0] <= 0.75) & (np.abs(obj[:, 1]) <= 0.15))
    assert np.all((goal[:, 0] >= 0.85) & (goal[:, 0] <= 1.15) & (np.abs(goal[:, 1]) <= 0.15))
    np.testing.assert_allclose(obj[:, 2], 0.03)
    np.testing.assert_allclose(goal[:, 2], 0.03)
    assert np.ptp(goal[:, 0]) > 0.25 and np.ptp(goal[:, 1]) > 0.25 and np.ptp(obj[:, 0]) > 0.25
    # goals lie beyond the arm's reach: the puck must slide there
    assert np.all(np.linalg.norm(goal[:, :2], axis=1) > REACH_R_MAX)
    # every goal starts at least 10 cm from its puck, so no episode starts solved
    assert not np.any(np.asarray(mjx_push.is_success(obj, goal, slide.env.cfg)))


def test_pick_and_place_goal_sampling(pnp_env):
    s = jax.jit(jax.vmap(pnp_env.reset))(jax.random.split(jax.random.PRNGKey(3), 2000))
    obj, goal = np.asarray(s.obs["achieved_goal"]), np.asarray(s.obs["desired_goal"])
    for p in (obj, goal):
        assert np.all((p[:, 0] >= 0.45) & (p[:, 0] <= 0.75) & (np.abs(p[:, 1]) <= 0.15))
    np.testing.assert_allclose(obj[:, 2], 0.02)
    assert np.all((goal[:, 2] >= 0.02 - 1e-6) & (goal[:, 2] <= 0.22 + 1e-6))
    on_surface = np.isclose(goal[:, 2], 0.02, atol=1e-6)
    assert 0.26 < on_surface.mean() < 0.34, on_surface.mean()  # 30 % on the surface
    air = goal[~on_surface, 2] - 0.02
    assert 0.09 < air.mean() < 0.11 and air.max() > 0.19 and air.min() < 0.01  # uniform in (0, 0.2)
    # the goal mocap (what the renderer draws) is where desired_goal says
    np.testing.assert_allclose(np.asarray(s.data.mocap_pos[:, pnp_env._goal_mocap]), goal, atol=1e-6)


# ---------------------------------------------------------------- reward semantics
def test_slide_reward_via_compute_reward(slide):
    s = slide.vreset(jax.random.PRNGKey(4))
    obj = s.obs["achieved_goal"]
    # slot 0: goal 1 cm from the puck (success, reward 0, terminated); the rest keep their far goals
    dg = s.obs["desired_goal"].at[0].set(obj[0] + jnp.array([0.01, 0.0, 0.0]))
    s = s.replace(obs={**s.obs, "desired_goal": dg})
    out = slide.vstep(s, jnp.zeros((N_SLOTS, 3)))
    fin = out.info["final_obs"]
    want = mjx_push.compute_reward(fin["achieved_goal"], fin["desired_goal"], slide.env.cfg)
    np.testing.assert_array_equal(np.asarray(out.reward), np.asarray(want))
    assert np.asarray(out.reward).tolist() == [0.0, -1.0, -1.0, -1.0]
    assert np.asarray(out.terminated).tolist() == [True, False, False, False]
    assert np.asarray(out.info["is_success"]).tolist() == [True, False, False, False]
    dense = EnvConfig(task="slide", reward_type="dense")
    d = np.linalg.norm(np.asarray(fin["achieved_goal"] - fin["desired_goal"]), axis=-1)
    np.testing.assert_allclose(
        np.asarray(mjx_push.compute_reward(fin["achieved_goal"], fin["desired_goal"], dense)), -d, rtol=1e-5
    )
    # 3-D distance: an air goal 6 cm straight above the resting cube is not reached
    cube = jnp.array([0.6, 0.0, 0.02])
    assert float(mjx_push.compute_reward(cube, cube + jnp.array([0.0, 0.0, 0.06]), slide.env.cfg)) == -1.0
    assert float(mjx_push.compute_reward(cube, cube + jnp.array([0.0, 0.0, 0.04]), slide.env.cfg)) == 0.0


# ---------------------------------------------------------------- reach guard
def test_reach_guard_keeps_arm_stable(slide):
    """Driving the ee straight out (beyond the ~0.8 m reach) and up stays finite: the target is clipped."""
    s = slide.vreset(jax.random.PRNGKey(5))
    out = jnp.tile(jnp.array([[1.0, 0.0, 0.0]]), (N_SLOTS, 1))
    for _ in range(12):
        s = slide.vstep(s, out)
        assert not np.any(np.asarray(s.info["nonfinite"]))
    ee = np.asarray(s.obs["observation"][:, :3])
    r = np.linalg.norm(ee[:, :2], axis=1)
    assert np.all((r > 0.75) & (r <= REACH_R_MAX + 0.01)), ee
    for _ in range(10):
        s = slide.vstep(s, jnp.tile(jnp.array([[0.0, 0.0, 1.0]]), (N_SLOTS, 1)))
    assert np.all(np.asarray(s.obs["observation"][:, 2]) <= REACH_Z_MAX + 0.01)
    assert np.all(np.isfinite(np.asarray(s.data.qpos)))


# ---------------------------------------------------------------- slide: scripted striking
def scripted_slide(obs):
    """Line up 10 cm behind the puck on the goal line, low, then strike through its centre at full speed.

    Once the puck moves the arm stops (a strike, not a push: pushing a round puck with a round
    finger drifts sideways). The puck leaves at about the ee's speed (up to 1.25 m/s) and slides
    on friction 0.04; success is checked every control step, so passing through the goal's 5 cm
    ball counts.
    """
    o = obs["observation"]
    ee, puck, pv, goal = o[..., :3], o[..., 6:9], o[..., 12:15], obs["desired_goal"]
    u, perp, rel, dist, along, lat = goal_line_frame(ee, puck, goal)
    z_hi, z_lo = 0.09, 0.02
    pre = puck[..., :2] - 0.10 * u

    def at(xy, z):
        return jnp.concatenate([xy, jnp.broadcast_to(z, xy.shape[:-1] + (1,))], -1)

    moving = jnp.linalg.norm(pv[..., :2], axis=-1, keepdims=True) > 0.004  # m per control step
    aligned = (jnp.abs(lat) < 0.005) & (along < -0.03)
    low = ee[..., 2:3] < z_lo + 0.01
    to_pre = jnp.linalg.norm(ee[..., :2] - pre, axis=-1, keepdims=True)
    close = jnp.linalg.norm(rel, axis=-1, keepdims=True) < 0.06
    strike = at(ee[..., :2] + 0.05 * u - lat * perp, z_lo)
    descend = at(pre, z_lo)
    lift = at(ee[..., :2], z_hi)
    go_pre = at(pre, jnp.where(to_pre > 0.03, z_hi, z_lo))
    target = jnp.where(
        aligned & low,
        strike,
        jnp.where(to_pre < 0.005, descend, jnp.where((ee[..., 2:3] < z_hi - 0.01) & ~aligned & close, lift, go_pre)),
    )
    target = jnp.where(moving, ee, target)
    return jnp.clip((target - ee) / 0.05, -1.0, 1.0)


def test_scripted_slide_succeeds(slide):
    wins, n = _play(slide, scripted_slide, episodes_per_slot=5, seed=7)
    print(f"scripted slide success {wins}/{n}")
    assert wins / n >= 0.6, (wins, n)


def test_slide_still_arm_never_succeeds(slide):
    """Chance level: a still arm never solves slide (goals start >= 10 cm away and the puck rests)."""
    wins, n = _play(slide, lambda obs: jnp.zeros(obs["observation"].shape[:-1] + (3,)), episodes_per_slot=1, seed=8)
    assert (wins, n) == (0, N_SLOTS)


# ---------------------------------------------------------------- pick-and-place: fingers, scripted grasping
def test_pick_and_place_fingers_follow_action(pnp):
    """Target width = measured width + 0.2 m x action, clipped to [0, 0.08]; each finger gets half."""
    s = pnp.vreset(jax.random.PRNGKey(9))
    np.testing.assert_allclose(np.asarray(s.obs["observation"][:, 6]), 0.0, atol=1e-6)
    act = jnp.zeros((N_SLOTS, 4)).at[:, 3].set(0.25)
    s = pnp.vstep(s, act)
    np.testing.assert_allclose(np.asarray(s.data.ctrl), 0.5 * 0.05, atol=1e-6)  # from width 0: 0.2 * 0.25
    for _ in range(3):
        s = pnp.vstep(s, act.at[:, 3].set(1.0))
    np.testing.assert_allclose(np.asarray(s.data.ctrl), pnp_mod.FINGER_MAX, atol=1e-6)  # clipped at 0.08
    w = np.asarray(s.obs["observation"][:, 6])
    np.testing.assert_allclose(w, np.asarray(jnp.sum(s.data.qpos[:, pnp.env._finger_qadr], -1)), atol=1e-6)
    assert np.all(w > 0.07), w  # open in 3 steps
    for _ in range(3):
        s = pnp.vstep(s, act.at[:, 3].set(-1.0))
    np.testing.assert_allclose(np.asarray(s.data.ctrl), 0.0, atol=1e-6)
    assert np.all(np.asarray(s.obs["observation"][:, 6]) < 0.01)  # nothing between the pads: closed
    assert not np.any(np.asarray(s.info["nonfinite"]))


GRASP_DZ = 0.015  # ee (the pads' lowest point) this far below the cube centre when grasping: pads span its middle 3 cm


def scripted_pick_and_place(obs, open_gripper=True):
    """Over the cube at 5 cm, open, descend, close; once held, lift (if low) and carry the cube to the goal, hold.

    Stateless, from the observation: the cube counts as held when the finger width is 3-4.6 cm (the
    pads squeeze the 4 cm cube a few mm) and the cube sits between the pads. Moves at full speed.
    """
    o = obs["observation"]
    ee, w, cube, goal = o[..., :3], o[..., 6:7], o[..., 7:10], obs["desired_goal"]
    rel = cube - ee
    dxy = jnp.linalg.norm(rel[..., :2], axis=-1, keepdims=True)
    held = (w > 0.03) & (w < 0.046) & (dxy < 0.02) & (rel[..., 2:3] > -0.005) & (rel[..., 2:3] < 0.035)
    far = jnp.linalg.norm(goal[..., :2] - cube[..., :2], axis=-1, keepdims=True) > 0.02
    lift_first = far & (cube[..., 2:3] < goal[..., 2:3]) & (ee[..., 2:3] < 0.03)
    carry = jnp.where(lift_first, ee + jnp.array([0.0, 0.0, 0.05]), goal - rel)
    hover = jnp.concatenate([cube[..., :2], jnp.where(dxy > 0.02, cube[..., 2:3] + 0.05, ee[..., 2:3])], -1)
    grasp_z = cube[..., 2:3] - GRASP_DZ
    descend = jnp.concatenate([cube[..., :2], grasp_z], -1)
    target = jnp.where(held, carry, jnp.where(dxy > 0.01, hover, descend))
    close = held | ((dxy <= 0.01) & (ee[..., 2:3] < grasp_z + 0.005))
    grip = jnp.where(close | (not open_gripper), -1.0, 1.0)
    return jnp.concatenate([jnp.clip((target - ee) / 0.05, -1.0, 1.0), grip], -1)


def _play_to_end(c, policy, episodes_per_slot, seed):
    """Full 50-step episodes (no termination); returns (held at the goal at the end, air goals, air wins, episodes)."""
    s = c.vreset(jax.random.PRNGKey(seed))
    policy = jax.jit(policy)
    wins = air = air_wins = 0
    for _ in range(episodes_per_slot * c.env.episode_length):
        s = c.vstep(s, policy(s.obs))
        assert not np.any(np.asarray(s.info["nonfinite"]))
        ended = np.asarray(s.truncated | s.terminated)
        if ended.any():
            assert ended.all()  # every slot runs exactly 50 steps
            ok = np.asarray(s.info["is_success"])
            up = np.asarray(s.info["final_obs"]["desired_goal"][:, 2]) > 0.05  # goal >= 3 cm above the resting cube
            wins += int(ok.sum())
            air += int(up.sum())
            air_wins += int((ok & up).sum())
    return wins, air, air_wins, c.vec.num_envs * episodes_per_slot


def test_scripted_pick_and_place_succeeds(pnp):
    """Grasp, lift, carry at full speed (5 cm per step) and hold: the 1 kg cube is at the goal after 50 steps."""
    wins, air, air_wins, n = _play_to_end(pnp, scripted_pick_and_place, episodes_per_slot=3, seed=7)
    print(f"scripted pick-and-place: cube at the goal after 50 steps {wins}/{n} (goals >= 3 cm up: {air_wins}/{air})")
    assert wins / n >= 0.6, (wins, n)
    assert air >= 3 and air_wins / air >= 0.6, (air_wins, air)


def test_pick_and_place_needs_the_gripper(pnp):
    """The same script with the fingers never opened cannot lift the cube: no air goal is reached."""
    wins, air, air_wins, n = _play_to_end(pnp, lambda obs: scripted_pick_and_place(obs, open_gripper=False), 2, seed=7)
    assert air >= 3 and air_wins == 0, (air_wins, air)


# ---------------------------------------------------------------- the report env's scripted policies, report dynamics
@pytest.mark.parametrize("task, at_least", [("slide", 4), ("pick_and_place", 30)])
def test_the_report_envs_scripted_policies_solve_here(task, at_least):
    """The report env's own scripted slide and pick-and-place (scripts/interop/report_scripts.py: 24 % and 100 % of
    its episodes there) through this package's Gymnasium id on MuJoCo C, 30 episodes (reset seeds 1000-1029): slide
    7 of 30 and pick-and-place 30 of 30 at the shipped physics. With the servos' velocity gain in the joints' damping
    (push's arrangement) a strike sent the puck 0.65x as far and the scripted slide solved 1 of 30 (docs/ENV.md)."""
    import os
    import sys

    import gymnasium as gym

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(__file__)), "scripts", "interop"))
    from scripted_in_mjx_push import IDS, play  # the task's id and one scripted episode, as docs/ENV.md measures it

    env = gym.make(IDS[task], backend="mujoco")
    wins = sum(play(env, task, seed)[0] for seed in range(1000, 1030))
    env.close()
    assert wins >= at_least, (task, wins)
