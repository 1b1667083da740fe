"""Episode-shaped replay buffer on the device: ``E`` rows of whole episodes, ``T`` = episode_length steps each.

    obs    (E, T+1, O)   observation at t = 0..L, L <= T the episode's length (L: the final, pre-reset one)
    ag     (E, T+1, G)   achieved goal at t = 0..L
    dg     (E, G)        the episode's desired goal
    action (E, T, A)
    fault  (E, T) bool   the step ended in a physics fault (metrics only; HER bootstraps it)
    length (E,) int32    transitions in a finished episode; 0 while empty or being written

Env slot ``i`` of ``N`` writes its k-th episode to row ``i + N * (k % (E // N))``, setting the row's length to 0
first, so an unfinished episode is never sampled. Sampling is uniform over stored transitions."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class ReplayBuffer:
    obs: jax.Array
    ag: jax.Array
    dg: jax.Array
    action: jax.Array
    fault: jax.Array
    length: jax.Array
    slot_row: jax.Array  # (N,) row each env slot is writing
    slot_t: jax.Array  # (N,) next transition index in that row
    slot_episodes: jax.Array  # (N,) episodes each slot has started

    @property
    def num_rows(self) -> int:
        return self.length.shape[0]

    @property
    def num_slots(self) -> int:
        return self.slot_row.shape[0]

    @property
    def episode_length(self) -> int:
        return self.action.shape[1]


def rows_for(capacity: int, episode_length: int, num_envs: int) -> int:
    """Number of episode rows for ``capacity`` transitions: a multiple of num_envs, >= 2 per slot."""
    per_slot = capacity // episode_length // num_envs
    if per_slot < 2:
        need = 2 * num_envs * episode_length
        raise ValueError(
            f"buffer_size={capacity} is too small for num_envs={num_envs} and episode_length="
            f"{episode_length}: it must hold at least 2 episodes per env slot, i.e. >= {need}"
        )
    return per_slot * num_envs


def init(
    capacity: int, num_envs: int, episode_length: int, obs_size: int, goal_size: int, action_size: int
) -> ReplayBuffer:
    """Empty buffer holding ``capacity`` transitions (rounded down to whole episodes per slot)."""
    e, t = rows_for(capacity, episode_length, num_envs), episode_length
    return ReplayBuffer(
        obs=jnp.zeros((e, t + 1, obs_size), jnp.float32),
        ag=jnp.zeros((e, t + 1, goal_size), jnp.float32),
        dg=jnp.zeros((e, goal_size), jnp.float32),
        action=jnp.zeros((e, t, action_size), jnp.float32),
        fault=jnp.zeros((e, t), bool),
        length=jnp.zeros((e,), jnp.int32),
        slot_row=jnp.arange(num_envs, dtype=jnp.int32),
        slot_t=jnp.zeros((num_envs,), jnp.int32),
        slot_episodes=jnp.zeros((num_envs,), jnp.int32),
    )


def add(
    buf: ReplayBuffer, obs: dict, action: jax.Array, next_obs: dict, done: jax.Array, fault: jax.Array
) -> ReplayBuffer:
    """Append one transition per env slot: obs, next_obs (the pre-reset one) dicts with leading (N,); action
    (N, A); done (N,) terminated or truncated; fault (N,) physics fault."""
    n, t_max = buf.num_slots, buf.episode_length
    row, t = buf.slot_row, buf.slot_t
    t_next = jnp.minimum(t + 1, t_max)
    obs_arr = buf.obs.at[row, t].set(obs["observation"]).at[row, t_next].set(next_obs["observation"])
    ag_arr = buf.ag.at[row, t].set(obs["achieved_goal"]).at[row, t_next].set(next_obs["achieved_goal"])
    # a full row ends the episode too (an env without time limit): never write past T
    done = done | (t_next >= t_max)
    length = buf.length.at[row].set(jnp.where(done, t_next, 0))
    episodes = buf.slot_episodes + done.astype(jnp.int32)
    rows_per_slot = buf.num_rows // n
    new_row = jnp.where(done, jnp.arange(n, dtype=jnp.int32) + n * (episodes % rows_per_slot), row)
    length = length.at[new_row].set(jnp.where(done, 0, length[new_row]))
    return buf.replace(
        obs=obs_arr,
        ag=ag_arr,
        dg=buf.dg.at[row].set(obs["desired_goal"]),
        action=buf.action.at[row, t].set(action),
        fault=buf.fault.at[row, t].set(fault),
        length=length,
        slot_row=new_row,
        slot_t=jnp.where(done, 0, t_next),
        slot_episodes=episodes,
    )


def size(buf: ReplayBuffer) -> jax.Array:
    """Number of sampleable transitions (finished episodes only)."""
    return jnp.sum(buf.length)


# jnp.searchsorted's: a binary search with no device loop; `mjx-push benchmark update --search-method` times others
SEARCH_METHOD = "scan_unrolled"


def row_cdf(buf: ReplayBuffer) -> jax.Array:
    """(E,) int32 cumulative transition counts over rows, once per buffer state for ``sample_indices``."""
    return jnp.cumsum(buf.length)


def sample_indices(
    buf: ReplayBuffer, key: jax.Array, shape, cdf: jax.Array | None = None
) -> tuple[jax.Array, jax.Array]:
    """(row, t) of transitions drawn uniformly from finished episodes (size(buf) > 0), rows by ``cdf``."""
    k_row, k_t = jax.random.split(key)
    cdf = row_cdf(buf) if cdf is None else cdf
    u = jax.random.uniform(k_row, shape) * cdf[-1]
    row = jnp.searchsorted(cdf, u, side="right", method=SEARCH_METHOD)
    row = jnp.clip(row, 0, buf.num_rows - 1).astype(jnp.int32)
    t = jnp.floor(jax.random.uniform(k_t, shape) * buf.length[row]).astype(jnp.int32)
    return row, jnp.minimum(t, buf.length[row] - 1)
