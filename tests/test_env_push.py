"""FrankaPush env: shapes, sampling, reward, mocap tracking, scripted pushing, batching, guards."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from conftest import all_finite, jit_quick

import mjx_push
from mjx_push.config import EnvConfig
from mjx_push.tools.scripted import scripted_push
from mjx_push.wrappers import VecEnv


def _keys(n, seed=0):
    return jax.random.split(jax.random.PRNGKey(seed), n)


# ---------------------------------------------------------------- config / flags
def test_xla_flag_in_effect():
    # CI runs jaxlib 0.10.x, where the flag exists and must be set before JAX started
    assert mjx_push.xla_flags.supported()
    assert mjx_push.xla_flags.in_effect()


def test_xla_flag_skipped_where_jaxlib_lacks_it(monkeypatch):
    monkeypatch.setattr(mjx_push.xla_flags, "supported", lambda: False)
    monkeypatch.setenv("XLA_FLAGS", "--xla_foo=1")
    assert mjx_push.xla_flags.configure() == "--xla_foo=1"


@pytest.mark.parametrize(
    "field,value",
    [
        ("reward_type", "shaped"),
        ("distance_threshold", 0.0),
        ("distance_threshold", -0.1),
        ("timestep", 0.0),
        ("timestep", 0.05),
        ("n_substeps", 0),
        ("solver_iterations", 0),
        ("ls_iterations", 0),
        ("dynamics", "slow"),
    ],
)
def test_bad_config_raises_naming_field(field, value):
    with pytest.raises(ValueError, match=f"env.{field}="):
        EnvConfig(**{field: value})


def test_wrong_action_shape_raises(push_env, push_reset):
    state = push_reset(jax.random.PRNGKey(0))
    with pytest.raises(ValueError, match=r"expected \(action_size,\) = \(3,\)"):
        push_env.step(state, jnp.zeros(4))
    with pytest.raises(ValueError, match="action_size"):
        jax.jit(push_env.step)(state, jnp.zeros((1, 3)))


def test_vec_env_num_envs_raises(push_env):
    for n in (0, -1, 2.0):
        with pytest.raises(ValueError, match="num_envs"):
            VecEnv(push_env, n)


# ---------------------------------------------------------------- shapes / reset
def test_sizes_and_shapes_under_jit(push_env, push_reset, push_step):
    assert (push_env.observation_size, push_env.goal_size, push_env.action_size) == (18, 3, 3)
    assert push_env.episode_length == 50
    s0 = push_reset(jax.random.PRNGKey(1))
    s1 = push_step(s0, jnp.array([0.2, -0.3, 0.1]))
    for s in (s0, s1):
        assert s.obs["observation"].shape == (18,) and s.obs["observation"].dtype == jnp.float32
        assert s.obs["achieved_goal"].shape == (3,) and s.obs["achieved_goal"].dtype == jnp.float32
        assert s.obs["desired_goal"].shape == (3,) and s.obs["desired_goal"].dtype == jnp.float32
        assert s.reward.shape == () and s.reward.dtype == jnp.float32
        assert s.terminated.dtype == jnp.bool_ and s.truncated.dtype == jnp.bool_
        assert s.step.dtype == jnp.int32
        assert set(s.info) == {"is_success", "nonfinite"}
        assert s.info["is_success"].dtype == jnp.bool_
    assert int(s1.step) == 1
    # identical pytree structure between reset and step (VecEnv selects between them)
    assert jax.tree.structure(s0) == jax.tree.structure(s1)
    assert set(s0.metrics) == set(s1.metrics)


def test_reset_samples_in_ranges_and_differ(push_reset):
    states = [push_reset(k) for k in _keys(16)]
    obj = np.stack([np.asarray(s.obs["achieved_goal"]) for s in states])
    goal = np.stack([np.asarray(s.obs["desired_goal"]) for s in states])
    for p in (obj, goal):
        assert np.all((p[:, 0] >= 0.45) & (p[:, 0] <= 0.75))
        assert np.all((p[:, 1] >= -0.15) & (p[:, 1] <= 0.15))
        np.testing.assert_allclose(p[:, 2], 0.02)
        assert len(np.unique(np.round(p[:, :2], 6), axis=0)) == 16  # every key a different sample
    assert not np.allclose(obj, goal)
    np.testing.assert_allclose(obj, np.stack([np.asarray(s.obs["observation"][6:9]) for s in states]))


def test_reset_obs_equals_real_forward_pass(push_env, push_reset):
    """The cheap reset (no physics) gives what MuJoCo's forward pass gives for the same qpos."""
    s = push_reset(jax.random.PRNGKey(3))
    m = push_env.mj_model
    d = mujoco.MjData(m)
    d.qpos[:] = np.asarray(s.data.qpos)
    d.qvel[:] = np.asarray(s.data.qvel)
    d.mocap_pos[:] = np.asarray(s.data.mocap_pos)
    d.mocap_quat[:] = np.asarray(s.data.mocap_quat)
    mujoco.mj_forward(m, d)
    obs = np.asarray(s.obs["observation"])
    ee = d.site("ee").xpos
    cube = d.body("object").xpos
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("ee").id, vel, 0)
    expected = np.concatenate([ee, vel[3:] * push_env.dt, cube, np.zeros(3), np.zeros(6)])
    np.testing.assert_allclose(obs, expected, atol=1e-5)
    # the derived poses written by reset match too
    for name, got, want in [
        ("xpos", s.data.xpos, d.xpos),
        ("geom_xpos", s.data.geom_xpos, d.geom_xpos),
        ("site_xpos", s.data.site_xpos, d.site_xpos),
        ("xquat", s.data.xquat, d.xquat),
    ]:
        np.testing.assert_allclose(np.asarray(got), want, atol=1e-5, err_msg=name)
    # and the ee sits where the task says it starts
    np.testing.assert_allclose(ee, [0.64, 0.0, 0.20], atol=0.005)


# ---------------------------------------------------------------- reward
def test_reward_and_success_around_threshold():
    ag = jnp.zeros((5, 3))
    dg = jnp.array([[0.0499, 0, 0], [0.05, 0, 0], [0.0501, 0, 0], [0, 0.03, 0.04], [0.1, 0, 0]])
    for rt, expected in [("sparse", [0.0, 0.0, -1.0, 0.0, -1.0]), ("dense", [-0.0499, -0.05, -0.0501, -0.05, -0.1])]:
        cfg = EnvConfig(reward_type=rt)
        np.testing.assert_allclose(np.asarray(mjx_push.compute_reward(ag, dg, cfg)), expected, atol=1e-6)
        assert np.asarray(mjx_push.is_success(ag, dg, cfg)).tolist() == [True, True, False, True, False]
    cfg = EnvConfig(distance_threshold=0.02)
    assert np.asarray(mjx_push.compute_reward(ag, dg, cfg)).tolist() == [-1.0] * 5


# ---------------------------------------------------------------- tracking
@pytest.mark.parametrize("axis", range(6))
def test_one_control_step_tracks_mocap(push_env, push_reset, push_step, axis):
    action = np.zeros(3, np.float32)
    action[axis % 3] = 1.0 if axis < 3 else -1.0
    s0 = push_reset(jax.random.PRNGKey(4))
    s1 = push_step(s0, jnp.asarray(action))
    moved = np.asarray(s1.obs["observation"][:3] - s0.obs["observation"][:3])
    assert np.linalg.norm(moved - push_env.cfg.action_scale * action) < 0.01, moved
    # hand z axis stays pointing down (within 8 deg: the servos pull the hand up to 4.7 deg off vertical on a
    # 5 cm move along x, as the report env's own model does in MuJoCo 3.17; docs/ENV.md)
    zaxis = np.asarray(s1.data.site_xmat[push_env._ee_site])[:, 2]
    assert np.degrees(np.arccos(np.clip(-zaxis[2], -1, 1))) < 8.0
    assert not bool(s1.terminated) and not bool(s1.info["nonfinite"])


def test_target_z_clipped_at_floor(push_reset, push_step):
    s = push_reset(jax.random.PRNGKey(5))
    for _ in range(8):  # 8 x 5 cm down from 0.2 m: the target is clipped at z = 0
        s = push_step(s, jnp.array([0.0, 0.0, -1.0]))
    z = float(s.obs["observation"][2])
    assert -0.005 < z < 0.01, z


# ---------------------------------------------------------------- scripted pushing
def test_scripted_push_succeeds(push_vec):
    """Each of the 4 slots plays its first 5 episodes (auto-reset): 20 random cube/goal pairs, pushed at
    3 cm per step by mjx_push.tools.scripted (the report env: 100 %; docs/ENV.md)."""
    per_slot = 5
    policy = jax.jit(lambda obs: scripted_push(obs, 0.03, push_vec.env.cfg.action_scale))
    s = push_vec.reset(jax.random.PRNGKey(7))
    n = push_vec.env.num_envs
    done_count = np.zeros(n, int)
    successes = np.zeros(n, int)
    for _ in range(per_slot * push_vec.env.episode_length):
        s = push_vec.step(s, policy(s.obs))
        ended = np.asarray(s.terminated | s.truncated)
        counted = ended & (done_count < per_slot)
        successes += counted & np.asarray(s.info["is_success"])
        done_count += ended
        if np.all(done_count >= per_slot):
            break
    assert np.all(done_count >= per_slot)
    rate = successes.sum() / (n * per_slot)
    print(f"scripted push success {rate:.2f} over {n * per_slot} episodes")
    assert rate >= 0.9, rate


def test_chance_success_rate_matches_source():
    """The scripted success above is not chance: cube/goal pairs from the sampler rarely start solved."""
    # chance success = goal already within 5 cm of the cube at reset (~7-9% in the source)
    cfg = EnvConfig()
    k1, k2 = jax.random.split(jax.random.PRNGKey(0))
    obj = jax.random.uniform(k1, (4000, 2), minval=jnp.array([0.45, -0.15]), maxval=jnp.array([0.75, 0.15]))
    goal = jax.random.uniform(k2, (4000, 2), minval=jnp.array([0.45, -0.15]), maxval=jnp.array([0.75, 0.15]))
    rate = float(jnp.mean(mjx_push.is_success(obj, goal, cfg)))
    assert 0.04 < rate < 0.12, rate


# ---------------------------------------------------------------- batching / auto-reset / NaN
def test_batched_step_equals_single_steps(push_vec, push_step):
    s = push_vec.reset(jax.random.PRNGKey(9))
    actions = jax.random.uniform(jax.random.PRNGKey(10), (push_vec.env.num_envs, 3), minval=-1, maxval=1)
    sb = push_vec.step(s, actions)
    assert not np.any(np.asarray(sb.terminated | sb.truncated))
    for i in range(push_vec.env.num_envs):
        si = jax.tree.map(lambda x: x[i], s)
        si = si.replace(info={k: v for k, v in si.info.items() if k != "final_obs"})
        out = push_step(si, actions[i])
        for k in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_allclose(np.asarray(sb.obs[k][i]), np.asarray(out.obs[k]), atol=1e-5, rtol=1e-5)
        # float32 vmap vs single-instance reductions differ in the last bits (1e-5 rad seen)
        np.testing.assert_allclose(np.asarray(sb.data.qpos[i]), np.asarray(out.data.qpos), atol=1e-4)
        assert float(sb.reward[i]) == float(out.reward)


def test_auto_reset_and_no_nan_over_random_rollout(push_vec):
    n = push_vec.env.num_envs
    s = push_vec.reset(jax.random.PRNGKey(11))
    key = jax.random.PRNGKey(12)
    resets = 0
    for t in range(push_vec.env.episode_length):
        key, k = jax.random.split(key)
        prev = s
        s = push_vec.step(s, jax.random.uniform(k, (n, 3), minval=-1, maxval=1))
        assert all_finite((s.obs, s.info["final_obs"], s.reward))
        assert not np.any(np.asarray(s.info["nonfinite"]))
        ended = np.asarray(s.terminated | s.truncated)
        if t == push_vec.env.episode_length - 1:
            assert np.all(ended)  # every slot's episode is over by the time limit
        if ended.any():
            resets += ended.sum()
            i = np.nonzero(ended)[0]
            # new episode's first observation: arm back at the neutral ee, step counter 0
            assert np.all(np.asarray(s.step)[i] == 0)
            ee = np.asarray(s.obs["observation"])[i, :3]
            np.testing.assert_allclose(ee, np.broadcast_to(push_vec.env.env.ee0, ee.shape), atol=1e-5)
            # final_obs is where the step went, not the new episode
            fin = np.asarray(s.info["final_obs"]["observation"])[i]
            assert not np.allclose(fin[:, :3], ee, atol=1e-3)
            assert np.all(np.asarray(s.info["final_obs"]["achieved_goal"])[i] != np.asarray(s.obs["achieved_goal"])[i])
            # each reset slot gets its own new cube, different from the one before
            new_cubes = np.asarray(s.obs["achieved_goal"])[i]
            assert not np.allclose(new_cubes, np.asarray(prev.obs["achieved_goal"])[i])
        running = ~ended
        if running.any():
            np.testing.assert_allclose(
                np.asarray(s.info["final_obs"]["observation"])[running], np.asarray(s.obs["observation"])[running]
            )
    assert resets >= n
    cubes = np.asarray(s.obs["achieved_goal"])
    assert len(np.unique(np.round(cubes, 6), axis=0)) == n


def test_nonfinite_physics_is_caught(push_reset, push_step):
    s = push_reset(jax.random.PRNGKey(13))
    s = push_step(s, jnp.array([0.5, 0.0, 0.0]))
    bad = s.replace(data=s.data.replace(qvel=s.data.qvel.at[0].set(jnp.nan)))
    out = push_step(bad, jnp.array([0.5, 0.0, 0.0]))
    assert bool(out.terminated) and bool(out.info["nonfinite"])
    assert float(out.reward) == 0.0 and float(out.metrics["nonfinite"]) == 1.0
    assert not bool(out.truncated)
    assert all_finite(out.obs) and all_finite(out.data.qpos)
    # a healthy step reports no fault
    ok = push_step(s, jnp.array([0.5, 0.0, 0.0]))
    assert not bool(ok.info["nonfinite"]) and float(ok.metrics["nonfinite"]) == 0.0


def test_nonfinite_physics_ends_only_that_slot_push(push_vec):
    state = push_vec.reset(jax.random.PRNGKey(5))
    action = jnp.zeros((push_vec.env.num_envs, 3)).at[:, 0].set(0.5)
    state = push_vec.step(state, action)
    bad = state.replace(data=state.data.replace(qvel=state.data.qvel.at[1, 0].set(jnp.nan)))
    clean, out = push_vec.step(state, action), push_vec.step(bad, action)
    flags = np.asarray(out.info["nonfinite"])
    assert flags.tolist() == [i == 1 for i in range(push_vec.env.num_envs)]
    assert int(out.step[1]) == 0  # slot 1 restarted
    np.testing.assert_array_equal(np.asarray(out.step)[~flags], np.asarray(clean.step)[~flags])
    assert all_finite(out.obs) and all_finite(out.data.qpos) and all_finite(out.data.qvel)
    for i in np.flatnonzero(~flags):
        np.testing.assert_array_equal(np.asarray(clean.obs["observation"])[i], np.asarray(out.obs["observation"])[i])


def test_nan_action_push_env_state_stays_finite(push_reset, push_step):
    s = push_reset(jax.random.PRNGKey(3))
    out = push_step(s, jnp.array([jnp.nan, jnp.nan, jnp.inf]))
    ref = push_step(s, jnp.array([0.0, 0.0, 0.0]))  # every non-finite entry -> 0
    assert all_finite(out.data.qpos) and all_finite(out.data.qvel) and all_finite(out.obs)
    np.testing.assert_array_equal(np.asarray(out.data.qpos), np.asarray(ref.data.qpos))
    assert float(out.metrics["nonfinite_action"]) == 1.0 and not bool(out.info["nonfinite"])


def test_truncation_at_episode_length(push_reset, push_step):
    s = push_reset(jax.random.PRNGKey(14))
    far = s.obs["achieved_goal"] + jnp.array([0.3, 0.0, 0.0])  # goal out of reach: no success
    s = s.replace(step=jnp.int32(48), obs={**s.obs, "desired_goal": far})
    s = push_step(s, jnp.zeros(3))
    assert int(s.step) == 49 and not bool(s.truncated) and not bool(s.terminated)
    s = push_step(s, jnp.zeros(3))
    assert int(s.step) == 50 and bool(s.truncated) and not bool(s.terminated)
    assert float(s.reward) == -1.0


def test_success_terminates(push_env, push_reset, push_step):
    s = push_reset(jax.random.PRNGKey(15))
    cube = s.obs["achieved_goal"]
    s = s.replace(obs={**s.obs, "desired_goal": cube + jnp.array([0.01, 0.0, 0.0])})
    out = push_step(s, jnp.array([0.0, 0.0, 1.0]))
    assert bool(out.info["is_success"]) and bool(out.terminated) and not bool(out.truncated)
    assert float(out.reward) == 0.0


# ---------------------------------------------------------------- Brax adapter
def test_brax_adapter_steps_under_jit(push_env):
    from brax.envs.wrappers import training

    from mjx_push.brax_env import BraxPushEnv

    benv = BraxPushEnv(push_env)
    assert (benv.observation_size, benv.action_size, benv.backend) == (21, 3, "mjx")
    env = training.wrap(benv, episode_length=2)  # EpisodeWrapper + VmapWrapper + AutoResetWrapper
    reset, step = jit_quick(env.reset), jit_quick(env.step)
    s = reset(jax.random.split(jax.random.PRNGKey(0), 2))
    assert s.obs.shape == (2, 21)
    first = np.asarray(s.obs)
    np.testing.assert_allclose(first[:, 18:], np.asarray(s.pipeline_state.obs["desired_goal"]))
    a = jnp.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    s = step(s, a)
    assert s.obs.shape == (2, 21) and s.reward.shape == (2,)
    moved = np.asarray(s.obs[:, :3]) - first[:, :3]
    np.testing.assert_allclose(moved, 0.05 * np.asarray(a), atol=0.01)
    assert np.all(np.asarray(s.done) == 0.0)
    s = step(s, a)  # episode_length=2: the time limit ends and auto-resets both slots
    assert np.all(np.asarray(s.done) == 1.0) and np.all(np.asarray(s.info["truncation"]) == 1.0)
    np.testing.assert_allclose(np.asarray(s.obs), first, atol=1e-6)
