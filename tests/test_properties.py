"""Property tests (hypothesis): env steps stay finite and in the workspace, HER rewards equal
compute_reward on the relabeled goals, and the buffer never hands out an unfilled slot.

Every jitted function is built once at module level (or is a conftest session fixture) and
reused across examples, so hypothesis examples cost microseconds to milliseconds, not compiles."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mjx_push
from agents.replay import buffer as rb
from agents.replay import her
from mjx_push.goals import GoalTask, compute_reward
from mjx_push.tasks.franka import TARGET_Z_MIN, XY_HIGH, XY_LOW
from mjx_push.tasks.push import OBJECT_Z

SETTINGS = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# ---------------------------------------------------------------- point env
POINT = mjx_push.make_env(
    mjx_push.EnvConfig(task="point", distance_threshold=0.1, episode_length=20, action_scale=0.15)
)
ROLLOUT = 24  # steps per example (past one episode: exercises truncation too)


@jax.jit
def _point_rollout(key, actions):
    """Step a single point env through ``actions`` (ROLLOUT, 2), auto-resetting; return every state's data."""

    def body(s, a):
        nxt = POINT.step(s, a)
        done = nxt.terminated | nxt.truncated
        fresh = POINT.reset(nxt.key)
        s2 = jax.tree.map(lambda x, y: jnp.where(done, x, y), fresh, nxt)
        return s2, (nxt.data, nxt.obs["observation"], nxt.reward, nxt.info["nonfinite"])

    return jax.lax.scan(body, POINT.reset(key), actions)[1]


unit = st.floats(-1.0, 1.0, allow_nan=False, width=32)
any_float = st.floats(allow_nan=True, allow_infinity=True, width=32)


@settings(max_examples=25, **SETTINGS)
@given(seed=st.integers(0, 2**31 - 1), actions=st.lists(st.tuples(unit, unit), min_size=ROLLOUT, max_size=ROLLOUT))
def test_point_steps_stay_finite_and_in_the_square(seed, actions):
    data, obs, reward, nonfinite = _point_rollout(jax.random.PRNGKey(seed), jnp.asarray(actions, jnp.float32))
    data = np.asarray(data)
    assert np.all(np.isfinite(data)) and np.all(np.isfinite(np.asarray(obs)))
    assert np.all(np.abs(data) <= 1.0)
    assert set(np.unique(np.asarray(reward)).tolist()) <= {-1.0, 0.0}
    assert not np.any(np.asarray(nonfinite))


@settings(max_examples=15, **SETTINGS)
@given(
    seed=st.integers(0, 2**31 - 1),
    actions=st.lists(st.tuples(any_float, any_float), min_size=ROLLOUT, max_size=ROLLOUT),
)
def test_point_any_action_even_nan_keeps_state_finite(seed, actions):
    data, obs, _, _ = _point_rollout(jax.random.PRNGKey(seed), jnp.asarray(actions, jnp.float32))
    assert np.all(np.isfinite(np.asarray(data))) and np.all(np.abs(np.asarray(data)) <= 1.0)


# ---------------------------------------------------------------- push env (few examples: each step is real physics)
PUSH_STEPS = 4


@settings(max_examples=4, **SETTINGS)
@given(
    seed=st.integers(0, 2**31 - 1),
    actions=st.lists(st.tuples(unit, unit, unit), min_size=PUSH_STEPS, max_size=PUSH_STEPS),
)
def test_push_steps_stay_finite_and_in_the_workspace(push_env, push_reset, push_step, seed, actions):
    s = push_reset(jax.random.PRNGKey(seed))
    ee0 = np.asarray(s.obs["observation"][:3])
    for i, a in enumerate(actions):
        s = push_step(s, jnp.asarray(a, jnp.float32))
        for leaf in (s.data.qpos, s.data.qvel, *jax.tree.leaves(s.obs)):
            assert np.all(np.isfinite(np.asarray(leaf)))
        assert not bool(s.info["nonfinite"])
        ee, cube = np.asarray(s.obs["observation"][:3]), np.asarray(s.obs["achieved_goal"])
        # the ee moves at most action_scale per axis per step (plus tracking slack), never below the floor
        reach = push_env.cfg.action_scale * (i + 1) + 0.02
        assert np.all(np.abs(ee - ee0) <= reach + 1e-6), (ee, ee0)
        assert ee[2] >= TARGET_Z_MIN - 0.01
        # the cube stays on the table inside (a margin around) its sampling box
        assert OBJECT_Z - 0.005 <= cube[2] <= OBJECT_Z + 0.05
        assert np.all(cube[:2] >= XY_LOW - 0.1) and np.all(cube[:2] <= XY_HIGH + 0.1)


# ---------------------------------------------------------------- buffer and HER
N, T, O, G, A = 3, 6, 2, 2, 2
CAP = N * T * 3  # 3 rows per slot: wraps around within an example
B = 64
ENV_CFG = mjx_push.EnvConfig(task="point", distance_threshold=0.3, episode_length=T)
_add = jax.jit(rb.add)
_sample_idx = jax.jit(lambda buf, key: rb.sample_indices(buf, key, (B,)))
_her = {s: jax.jit(lambda buf, key, s=s: her.sample(buf, key, B, GoalTask(ENV_CFG), s, 0.8)) for s in her.STRATEGIES}


def _fill(dones, rng):
    """Feed random transitions with the given done pattern (steps, N) through rb.add.

    Returns the buffer and a plain-Python model of which rows hold finished episodes (length).
    """
    buf = rb.init(CAP, N, T, O, G, A)
    rows = CAP // T
    model_len = [0] * rows
    row = list(range(N))
    t = [0] * N
    eps = [0] * N
    for d in dones:
        obs = {
            "observation": rng.normal(size=(N, O)).astype(np.float32),
            "achieved_goal": rng.uniform(-1, 1, size=(N, G)).astype(np.float32),
            "desired_goal": rng.uniform(-1, 1, size=(N, G)).astype(np.float32),
        }
        nxt = {k: rng.uniform(-1, 1, size=v.shape).astype(np.float32) for k, v in obs.items()}
        action = rng.uniform(-1, 1, size=(N, A)).astype(np.float32)
        done = np.asarray(d, bool)
        buf = _add(buf, obs, action, nxt, done, np.zeros(N, bool))
        for i in range(N):
            t[i] += 1
            model_len[row[i]] = 0
            if done[i] or t[i] >= T:
                model_len[row[i]] = t[i]
                eps[i] += 1
                row[i] = i + N * (eps[i] % (rows // N))
                model_len[row[i]] = 0
                t[i] = 0
    return buf, model_len


dones_st = st.lists(st.lists(st.booleans(), min_size=N, max_size=N), min_size=1, max_size=40)


@settings(max_examples=30, **SETTINGS)
@given(dones=dones_st, seed=st.integers(0, 2**31 - 1))
def test_buffer_never_returns_an_unfilled_slot(dones, seed):
    buf, model_len = _fill(dones, np.random.default_rng(seed))
    length = np.asarray(buf.length)
    assert length.tolist() == model_len  # finished episodes only, with their true lengths
    if length.sum() == 0:
        return  # nothing finished yet: nothing may be sampled (the loop prefills a full episode first)
    row, t = (np.asarray(x) for x in _sample_idx(buf, jax.random.PRNGKey(seed)))
    assert np.all(length[row] > 0), (row, length)
    assert np.all((t >= 0) & (t < length[row]))


@pytest.mark.parametrize("strategy", her.STRATEGIES)
@settings(max_examples=10, **SETTINGS)
@given(dones=dones_st, seed=st.integers(0, 2**31 - 1))
def test_her_rewards_equal_compute_reward_on_relabeled_goals(strategy, dones, seed):
    buf, _ = _fill(dones, np.random.default_rng(seed))
    if int(rb.size(buf)) == 0:
        return
    batch, info = _her[strategy](buf, jax.random.PRNGKey(seed))
    row, t, goal = (np.asarray(info[k]) for k in ("row", "t", "goal"))
    next_ag = np.asarray(buf.ag)[row, t + 1]
    np.testing.assert_array_equal(np.asarray(batch.reward), np.asarray(compute_reward(next_ag, goal, ENV_CFG)))
    # the goal the agent sees is the relabeled one, and unrelabeled rows keep the episode's goal
    np.testing.assert_array_equal(np.asarray(batch.obs)[:, O:], goal)
    keep = ~np.asarray(info["relabeled"])
    np.testing.assert_array_equal(goal[keep], np.asarray(buf.dg)[row[keep]])
    if strategy == "none":
        assert not np.any(np.asarray(info["relabeled"]))
    length, ag = np.asarray(buf.length), np.asarray(buf.ag)
    lo = {"future": t + 1, "final": length[row], "episode": np.ones_like(t)}.get(strategy)
    for j in np.flatnonzero(~keep):  # a relabeled goal is an achieved goal of the same episode, in range
        assert any(np.array_equal(ag[row[j], g], goal[j]) for g in range(lo[j], length[row[j]] + 1)), j
