"""Episode buffer and in-graph HER against a small numpy reference."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.replay import buffer as rb
from agents.replay import her
from mjx_push.config import EnvConfig
from mjx_push.goals import GoalTask

T = 5


def _obs(ep, t, n):
    # achieved goal encodes (episode id, time index) so every relabeled goal names its source
    ag = np.stack([ep, t, np.zeros(n)], -1).astype(np.float32)
    return {
        "observation": (ep * 100 + t)[:, None].astype(np.float32),
        "achieved_goal": ag,
        "desired_goal": np.stack([ep, -np.ones(n), np.ones(n)], -1).astype(np.float32),
    }


def _fill(lengths_per_slot, n=2, capacity=2 * 2 * T, partial=None):
    """Feed episodes of the given lengths into an n-slot buffer; return buffer + reference episodes."""
    buf = rb.init(capacity, n, T, 1, 3, 1)
    add = jax.jit(rb.add)
    ep_ids = np.array([10 * (i + 1) for i in range(n)], float)  # current episode id per slot
    t = np.zeros(n, int)
    queues = [list(l) for l in lengths_per_slot]
    finished = []
    steps = max(sum(l) for l in lengths_per_slot) + (partial or 0)
    for _ in range(steps):
        cur_len = np.array([q[0] if q else T for q in queues])
        done = t + 1 >= cur_len
        o, o2 = _obs(ep_ids, t, n), _obs(ep_ids, t + 1, n)
        buf = add(buf, o, jnp.asarray(t[:, None], jnp.float32), o2, jnp.asarray(done), jnp.zeros(n, bool))
        for i in range(n):
            if done[i] and queues[i]:
                finished.append((i, ep_ids[i], cur_len[i]))
                queues[i].pop(0)
                ep_ids[i] += 1
                t[i] = 0
            else:
                t[i] += 1
    return buf, finished


def test_rows_for_rejects_too_small_buffer():
    with pytest.raises(ValueError, match="buffer_size"):
        rb.rows_for(capacity=50, episode_length=50, num_envs=1)


def test_wraparound_keeps_newest_and_drops_unfinished():
    # Two rows per slot (slot 0: rows 0, 2; slot 1: rows 1, 3), 11 steps.
    # slot 0: episodes 10, 11, 12 of lengths 3, 5, 2, then a 4th (unfinished) starts in 11's row.
    # slot 1: episodes 20, 21 of length 5, then an unfinished one starts in 20's row.
    buf, finished = _fill([[3, 5, 2], [5, 5]], partial=1)
    length = np.asarray(buf.length)
    ep_of_row = np.asarray(buf.ag[:, 0, 0])
    stored = {(float(ep_of_row[r]), int(length[r])) for r in range(buf.num_rows) if length[r] > 0}
    assert stored == {(12.0, 2), (21.0, 5)}
    assert int(rb.size(buf)) == 7
    row, t = rb.sample_indices(buf, jax.random.PRNGKey(0), (4000,))
    row, t = np.asarray(row), np.asarray(t)
    assert np.all(length[row] > 0) and np.all(t < length[row]) and np.all(t >= 0)
    # uniform over transitions: each of the 7 stored transitions about 1/7 of the draws
    counts = np.bincount(row * T + t, minlength=buf.num_rows * T)
    assert np.count_nonzero(counts) == 7
    nz = counts[counts > 0] / len(row)
    assert np.allclose(nz, 1 / 7, atol=0.02)


ENV_CFG = EnvConfig(task="point", distance_threshold=0.5, episode_length=T)


@pytest.mark.parametrize("strategy", ["future", "final", "episode", "none"])
def test_her_relabeling_matches_reference(strategy):
    buf, _ = _fill([[3, 5, 4], [5, 2, 5]])
    batch, info = her.sample(buf, jax.random.PRNGKey(1), 20000, GoalTask(ENV_CFG), strategy, 0.8)
    row, t = np.asarray(info["row"]), np.asarray(info["t"])
    goal, relabeled = np.asarray(info["goal"]), np.asarray(info["relabeled"])
    length = np.asarray(buf.length)[row]
    ep = np.asarray(buf.ag)[row, 0, 0]
    # the agent input is [observation, goal] at t and t+1 of the same episode
    np.testing.assert_allclose(np.asarray(batch.obs)[:, 0], ep * 100 + t)
    np.testing.assert_allclose(np.asarray(batch.next_obs)[:, 0], ep * 100 + t + 1)
    np.testing.assert_allclose(np.asarray(batch.obs)[:, 1:], goal)
    np.testing.assert_allclose(np.asarray(batch.action)[:, 0], t)
    if strategy == "none":
        assert not relabeled.any()
    else:
        assert abs(relabeled.mean() - 0.8) < 0.01
    # relabeled goals come from the same episode, at the index the strategy allows
    r = relabeled
    assert np.all(goal[r, 0] == ep[r])
    g_idx = goal[r, 1]
    if strategy == "future":
        assert np.all(g_idx >= t[r] + 1) and np.all(g_idx <= length[r])
        # every allowed future index is drawn: t'=t+1..L uniformly (check one case)
        sel = r & (length == 5) & (t == 1)
        vals, cnt = np.unique(goal[sel, 1], return_counts=True)
        assert list(vals) == [2, 3, 4, 5] and cnt.min() > 0.6 * cnt.max()
    elif strategy == "final":
        assert np.all(g_idx == length[r])
    elif strategy == "episode":
        assert np.all(g_idx >= 1) and np.all(g_idx <= length[r])
        assert set(np.unique(g_idx[length[r] == 5])) == {1, 2, 3, 4, 5}
    # not relabeled: the episode's own desired goal
    np.testing.assert_allclose(goal[~r], np.stack([ep[~r], -np.ones((~r).sum()), np.ones((~r).sum())], -1))
    # rewards and terminals recomputed from the achieved goal at t+1 and the (new) goal
    next_ag = np.stack([ep, t + 1, np.zeros_like(ep)], -1)
    d = np.linalg.norm(next_ag - goal, axis=-1)
    np.testing.assert_array_equal(np.asarray(batch.reward), np.where(d <= 0.5, 0.0, -1.0))
    np.testing.assert_array_equal(np.asarray(batch.discount), np.where(d <= 0.5, 0.0, 1.0))
    if strategy == "future":
        # relabeling turns failures into successes: reward 0 exactly where the goal is the next ag
        assert np.all(np.asarray(batch.reward)[r][g_idx == t[r] + 1] == 0.0)
        assert np.all(np.asarray(batch.reward)[r][g_idx > t[r] + 1] == -1.0)


def test_truncation_and_fault_bootstrap_success_terminates():
    cfg = EnvConfig(task="point", distance_threshold=0.01, episode_length=T, terminate_on_success=False)
    buf = rb.init(2 * T, 1, T, 1, 3, 1)
    for t in range(T):  # one truncated episode; a physics fault at t=2
        o, o2 = _obs(np.array([1.0]), np.array([t]), 1), _obs(np.array([1.0]), np.array([t + 1]), 1)
        buf = rb.add(buf, o, jnp.zeros((1, 1)), o2, jnp.array([t == T - 1]), jnp.array([t == 2]))
    batch, info = her.sample(buf, jax.random.PRNGKey(0), 500, GoalTask(cfg), "none", 0.0)
    t = np.asarray(info["t"])
    disc = np.asarray(batch.discount)
    # the last (time-limit) transition bootstraps, and so does the faulted one: crashing the
    # simulator must not be a way out of the -1 per step
    assert np.any(t == 2) and np.any(t == T - 1)
    assert np.all(disc == 1.0)
    # with terminate_on_success, reaching the goal is terminal (no bootstrap)
    cfg2 = EnvConfig(task="point", distance_threshold=0.01, episode_length=T, terminate_on_success=True)
    batch, info = her.sample(buf, jax.random.PRNGKey(0), 500, GoalTask(cfg2), "final", 1.0)
    t = np.asarray(info["t"])
    assert np.all(np.asarray(batch.discount)[t == T - 1] == 0.0)
    assert np.all(np.asarray(batch.reward)[t == T - 1] == 0.0)


def test_stored_terminal_rule_bootstraps_relabeled_successes():
    """terminal_rule='stored' (Stable-Baselines3 2.2.1): a sample relabeled with a goal it reaches gets
    reward 0 but keeps its episode's own termination, so it bootstraps unless the episode ended there
    on success; 'relabeled' makes every such sample terminal."""
    cfg = EnvConfig(task="point", distance_threshold=0.01, episode_length=T, terminate_on_success=True)
    buf = rb.init(2 * T, 1, T, 1, 3, 1)
    for t in range(T):  # one truncated episode (its own goal never reached)
        o, o2 = _obs(np.array([1.0]), np.array([t]), 1), _obs(np.array([1.0]), np.array([t + 1]), 1)
        buf = rb.add(buf, o, jnp.zeros((1, 1)), o2, jnp.array([t == T - 1]), jnp.array([False]))
    key = jax.random.PRNGKey(3)
    relabeled, info = her.sample(buf, key, 400, GoalTask(cfg), "future", 1.0, terminal_rule="relabeled")
    stored, info2 = her.sample(buf, key, 400, GoalTask(cfg), "future", 1.0, terminal_rule="stored")
    np.testing.assert_array_equal(np.asarray(info["t"]), np.asarray(info2["t"]))
    np.testing.assert_array_equal(np.asarray(relabeled.reward), np.asarray(stored.reward))
    reached = np.asarray(relabeled.reward) == 0.0  # relabeled with the very next achieved goal
    assert reached.any() and (~reached).any()
    assert np.all(np.asarray(relabeled.discount)[reached] == 0.0)
    assert np.all(np.asarray(stored.discount) == 1.0)  # the episode never ended on success
    with pytest.raises(ValueError, match="terminal_rule='sb3' is not allowed"):
        her.sample(buf, key, 4, GoalTask(cfg), "future", 1.0, terminal_rule="sb3")
