"""Hindsight Experience Replay, in-graph: sample a batch from the episode buffer and relabel goals.

Strategies (Andrychowicz et al. 2017; the report's section 3.3):
  future   goal = achieved goal at a uniformly drawn later step t' in [t+1, L] of the same episode
  final    goal = achieved goal at the episode's end, index L
  episode  goal = achieved goal at a uniformly drawn step in [1, L] of the same episode
  none     no relabeling
A transition is relabeled with probability ``relabel_prob`` (``agents.config.relabel_prob``: k / (k + 1) = 0.8
for k = 4).
Rewards are recomputed with the env's own ``compute_reward``; when the env terminates on success,
the transition is terminal for the (relabeled) goal it reaches (``terminal_rule="relabeled"``), or,
with ``terminal_rule="stored"`` (Stable-Baselines3 2.2.1's rule), only where its own episode ended
on success, whatever goal it was relabeled with. A physics fault (a non-finite
state the env caught) ends the episode but is not part of the task: its transition bootstraps like
a time-limit truncation, so a policy cannot escape the -1 per step by crashing the simulator
(a terminal there would be worth -1 against about -1 / (1 - gamma) for going on).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from agents.algos.types import Transition
from agents.config import HER_STRATEGIES as STRATEGIES
from agents.config import HER_TERMINALS
from agents.replay import buffer as rb
from mjx_push.goals import compute_reward, is_success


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


def sample(buf: rb.ReplayBuffer, key: jax.Array, batch_size: int, env_cfg, strategy: str, relabel_prob,
           cdf: jax.Array | None = None, terminal_rule: str = "relabeled"):
    """Draw ``batch_size`` transitions and relabel them. Returns (Transition, info dict).

    relabel_prob: a float or a traced f32 scalar (per-seed sweeps); cdf: ``rb.row_cdf(buf)``,
    computed once when many batches are drawn from one buffer state; terminal_rule: relabeled | stored
    (see the module docstring)."""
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
    reward = compute_reward(next_ag, goal, env_cfg)
    terminal = jnp.zeros((batch_size,), bool)
    if env_cfg.terminate_on_success:
        terminal = is_success(next_ag, goal if terminal_rule == "relabeled" else buf.dg[row], env_cfg)
    batch = Transition(
        obs=jnp.concatenate([buf.obs[row, t], goal], axis=-1),
        action=buf.action[row, t],
        reward=reward,
        next_obs=jnp.concatenate([buf.obs[row, t + 1], goal], axis=-1),
        discount=1.0 - terminal.astype(jnp.float32),
    )
    return batch, {"row": row, "t": t, "goal": goal, "relabeled": relabeled}
