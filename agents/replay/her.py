"""Hindsight Experience Replay, in-graph: sample a batch from the episode buffer and relabel goals.

Strategies (Andrychowicz et al. 2017; the report's section 3.3), for transition t of an episode of length L:
  future   the achieved goal at a uniformly drawn later step t' in [t+1, L]
  final    the achieved goal at L
  episode  the achieved goal at a uniformly drawn step in [1, L]
  none     no relabeling
A transition is relabeled with probability ``relabel_prob`` (k / (k + 1)), its reward and success the goal env's
``compute_reward`` and ``is_success`` (``mjx_push.goals.GoalTask``'s contract: any env with them trains here).
Where the env terminates on success a transition is terminal for the goal it reaches (``terminal_rule="relabeled"``)
or where its episode ended on success (``"stored"``, SB3 2.2.1's rule). A physics fault bootstraps like a
truncation: a terminal there would let a policy escape the -1 per step by crashing the simulator."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from agents.algos.types import Transition
from agents.config import HER_STRATEGIES as STRATEGIES
from agents.config import HER_TERMINALS
from agents.config import relabel_prob as relabel_prob  # k / (k + 1), the traced form of train.n_sampled_goal
from agents.replay import buffer as rb


def her_goal_index(key: jax.Array, t: jax.Array, length: jax.Array, strategy: str) -> jax.Array:
    """Index into the episode's achieved goals (0..L) for relabeling transition t of an episode of length L."""
    u = jax.random.uniform(key, t.shape)
    if strategy == "future":
        idx = t + 1 + jnp.floor(u * (length - t)).astype(jnp.int32)
        return jnp.minimum(idx, length)
    if strategy == "final":
        return length
    if strategy == "episode":
        return jnp.minimum(1 + jnp.floor(u * length).astype(jnp.int32), length)
    raise ValueError(f"her.strategy={strategy!r} has no goal index; choose one of {STRATEGIES}")


def sample(
    buf: rb.ReplayBuffer,
    key: jax.Array,
    batch_size: int,
    env,
    strategy: str,
    relabel_prob,
    cdf: jax.Array | None = None,
    terminal_rule: str = "relabeled",
):
    """(Transition (B,), info) of ``batch_size`` relabeled transitions. env: the goal env (``compute_reward``,
    ``is_success``, ``terminates_on_success``); relabel_prob: float or traced f32; cdf: ``rb.row_cdf(buf)`` if
    already computed; terminal_rule: relabeled | stored."""
    if strategy not in STRATEGIES:
        raise ValueError(f"her.strategy={strategy!r} is not allowed; choose one of {STRATEGIES}")
    if terminal_rule not in HER_TERMINALS:
        raise ValueError(f"her.terminal_rule={terminal_rule!r} is not allowed; choose one of {HER_TERMINALS}")
    k_idx, k_goal, k_mask = jax.random.split(key, 3)
    row, t = rb.sample_indices(buf, k_idx, (batch_size,), cdf)
    length = buf.length[row]
    goal = buf.dg[row]
    relabeled = jnp.zeros((batch_size,), bool)
    if strategy != "none":
        g_idx = her_goal_index(k_goal, t, length, strategy)
        relabeled = jax.random.uniform(k_mask, (batch_size,)) < relabel_prob
        goal = jnp.where(relabeled[:, None], buf.ag[row, g_idx], goal)
    next_ag = buf.ag[row, t + 1]
    reward = env.compute_reward(next_ag, goal)
    terminal = jnp.zeros((batch_size,), bool)
    if env.terminates_on_success:
        terminal = env.is_success(next_ag, goal if terminal_rule == "relabeled" else buf.dg[row])
    batch = Transition(
        obs=jnp.concatenate([buf.obs[row, t], goal], axis=-1),
        action=buf.action[row, t],
        reward=reward,
        next_obs=jnp.concatenate([buf.obs[row, t + 1], goal], axis=-1),
        discount=1.0 - terminal.astype(jnp.float32),
    )
    return batch, {"row": row, "t": t, "goal": goal, "relabeled": relabeled}
