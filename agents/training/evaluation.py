"""The loop's evaluation: ``episodes`` deterministic episodes of the policy as it stands at the end of a chunk.

``after``: the episodes run once the chunk's training steps are done, on the critical path. ``overlap``: a frozen
copy of the policy (``PolicyParams``) and its episodes form a *lane* that rides in the physics batch of the next
chunks' training steps (one physics call of num_envs + the lanes' episodes), so evaluation costs no control steps
of its own. With chunks of n vector steps and episodes of T, L = ceil(T / n) lanes are in flight (``lanes_for``);
all of them ride every step of a chunk, so at its end the oldest has had its T steps (an episode that ended stays
as it ended): it is reported, L chunks after its policy, and a lane of the chunk's own policy starts. Both modes
give the same numbers: a lane's episodes start from the same keys and see the same policy and physics."""

from __future__ import annotations

import math
from typing import Any, Callable

import jax
import jax.numpy as jnp
from flax import struct

from mjx_push.rollout import Episodes, advance, rollout, start_episodes, success_and_distance

MODES = ("overlap", "after")  # what train.evaluation=auto resolves to: overlap on an accelerator, after on the CPU


def lanes_for(chunk_steps: int, episode_length: int) -> int:
    """Lanes in flight for chunks of ``chunk_steps`` vector steps: the chunks an evaluation's episodes span."""
    return math.ceil(episode_length / chunk_steps)


@struct.dataclass
class Lanes:
    """Evaluations in flight, youngest first: leading axis (L,) on every leaf."""

    policy: Any  # PolicyParams (L, ...): the frozen policy each lane evaluates
    episodes: Episodes  # (L, E, ...) its episodes as far as they went
    key: jax.Array  # (L, 2) the key its episodes were reset from (a drain re-runs them from it)
    chunk: jax.Array  # (L,) int32 the chunk (0-based) whose policy it is; -1: a placeholder, not reported


def metrics(ep: Episodes, chunk: jax.Array) -> dict:
    """What an evaluation reports: success rate, mean final distance (m) and the chunk of its policy."""
    success, dist = success_and_distance(ep)
    return {"eval_success": success, "eval_final_distance": dist, "eval_chunk": jnp.asarray(chunk, jnp.int32)}


def make_evaluate_policy(env, agent, episodes: int) -> Callable:
    """``evaluate(policy params, key, chunk) -> metrics``: ``episodes`` episodes of the deterministic policy
    (``mjx_push.rollout``) from the resets of ``key``."""

    def evaluate(params, key, chunk):
        ep = rollout(env, lambda obs, _: agent.policy(params, policy_input(obs)), episodes, key)
        return metrics(ep, chunk)

    return evaluate


def policy_input(obs: dict) -> jax.Array:
    """The agent's input: [observation, desired_goal] concatenated. (..., obs_size)."""
    return jnp.concatenate([obs["observation"], obs["desired_goal"]], axis=-1)


def start_lane(env, episodes: int, params, key: jax.Array, chunk) -> Lanes:
    """One lane (leading axis 1) evaluating ``params`` from the resets of ``key``."""
    ep = start_episodes(env, episodes, key)
    one = lambda x: x[None]
    return Lanes(jax.tree.map(one, params), jax.tree.map(one, ep), key[None], jnp.full((1,), chunk, jnp.int32))


def take(lanes: Lanes, lo: int, hi: int) -> Lanes:
    return jax.tree.map(lambda x: x[lo:hi], lanes)


def join(a: Lanes, b: Lanes) -> Lanes:
    return jax.tree.map(lambda x, y: jnp.concatenate([x, y]), a, b)


def riders(agent, lanes: Lanes):
    """(states (L * E, ...), deterministic actions (L * E, A)) of every lane's episodes, for ``VecEnv.step``."""
    obs = lanes.episodes.state.obs
    actions = jax.vmap(lambda p, o: agent.policy(p, policy_input(o)))(lanes.policy, obs)  # (L, E, A)
    flat = lambda x: x.reshape((x.shape[0] * x.shape[1],) + x.shape[2:])  # explicit: mjx.Data has empty leaves
    return jax.tree.map(flat, lanes.episodes.state), flat(actions)


def ride(lanes: Lanes, nxt) -> Lanes:
    """``lanes`` after the step whose next states (L * E, ...) ``VecEnv.step`` returned."""
    n = lanes.chunk.shape[0]
    nxt = jax.tree.map(lambda x: x.reshape((n, x.shape[0] // n) + x.shape[1:]), nxt)
    return lanes.replace(episodes=jax.vmap(advance)(lanes.episodes, nxt))


def lane_metrics(lanes: Lanes) -> dict:
    """``metrics`` of each lane: (L,) leaves."""
    return jax.vmap(metrics)(lanes.episodes, lanes.chunk)


def make_drain(env, agent, episodes: int) -> Callable:
    """``drain(lanes) -> metrics (L,)``: every lane's evaluation run again whole from its key and policy (the numbers
    the lane would report when done), for the chunks whose lanes have not ended when a run stops."""
    evaluate = make_evaluate_policy(env, agent, episodes)
    return lambda lanes: jax.vmap(evaluate)(lanes.policy, lanes.key, lanes.chunk)
