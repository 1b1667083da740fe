"""Episodes of a policy: the one rollout the training loop's evaluation, ``mjx-push evaluate``, ``video`` and
``fidelity`` run, and its two halves (``start_episodes``, ``advance``) for episodes stepped inside another batch.
Pure and jittable."""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp

from mjx_push.wrappers import select_slots


class Episodes(NamedTuple):
    state: Any  # EnvState (N,): each episode's last state (an ended one stays as it ended)
    done: jax.Array  # (N,) bool: the episode ended (terminated or truncated)
    success: jax.Array  # (N,) bool: the goal was reached at some step before the end
    records: Any  # what ``record`` returned, stacked over the episode length: (T, N, ...); None without one


def success_and_distance(ep: Episodes) -> tuple:
    """(share of episodes that reached the goal, mean final distance to the goal in m), float32 scalars."""
    dist = jnp.linalg.norm(ep.state.obs["achieved_goal"] - ep.state.obs["desired_goal"], axis=-1)
    return jnp.mean(ep.success.astype(jnp.float32)), jnp.mean(dist)


def start_episodes(env, episodes: int, key: jax.Array) -> Episodes:
    """``episodes`` fresh episodes of the single-instance ``env``, reset from ``jax.random.split(key, episodes)``."""
    start = jax.vmap(env.reset)(jax.random.split(key, episodes))
    zeros = jnp.zeros((episodes,), bool)
    state, done, success = batched_like((start, zeros, zeros), key)
    return Episodes(state, done, success, None)


def advance(ep: Episodes, nxt) -> Episodes:
    """``ep`` after one step that reached ``nxt`` (N,): an episode that had ended stays as it ended; success counts
    the steps of live episodes only."""
    live = ~ep.done
    success = ep.success | (live & nxt.info["is_success"])
    return Episodes(select_slots(ep.done, ep.state, nxt), ep.done | nxt.terminated | nxt.truncated, success, None)


def rollout(
    env,
    policy: Callable,
    episodes: int,
    key: jax.Array,
    record: Optional[Callable] = None,
    action_key: Optional[jax.Array] = None,
) -> Episodes:
    """``episodes`` episodes of ``policy(obs dict (N, ...), key) -> actions (N, A)`` on the single-instance ``env``,
    for ``env.episode_length`` steps, from resets keyed ``jax.random.split(key, episodes)``. The policy gets ``key``
    at every step, or step t's key of ``jax.random.split(action_key, T)`` where ``action_key`` is given.
    ``record(state, action, next_state, live)`` returns what to keep of each step (``live``: (N,) bool, the
    episode had not ended before it)."""

    def step(ep: Episodes, k):
        action = policy(ep.state.obs, k)
        nxt = jax.vmap(env.step)(ep.state, action)
        rec = None if record is None else record(ep.state, action, nxt, ~ep.done)
        return advance(ep, nxt), rec

    if action_key is None:
        body, keys = (lambda c, _: step(c, key)), None
    else:
        body, keys = step, jax.random.split(action_key, env.episode_length)
    ep, records = jax.lax.scan(body, start_episodes(env, episodes, key), keys, length=env.episode_length)
    return ep._replace(records=records)


def batched_like(tree, key: jax.Array):
    """``tree`` unchanged in value, every leaf made to depend on ``key``: under a vmap over seeds, a reset leaf
    that does not (the neutral pose) is unbatched, and a scan carry that starts so and ends batched makes JAX
    re-trace the body (the physics) until the batching settles."""
    zero = jnp.zeros((), jnp.int32) * jax.random.key_data(key).ravel()[0].astype(jnp.int32)

    def tie(x):
        return x | (zero != 0) if x.dtype == jnp.bool_ else x + zero.astype(x.dtype)

    return jax.tree.map(tie, tree)
