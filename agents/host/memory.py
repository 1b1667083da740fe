"""How much device memory a run needs, checked before anything is allocated: states from ``jax.eval_shape`` of the
init functions, a gradient step's working set by a formula; ``MemoryBudgetError`` names settings that fit."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional

import jax
import jax.numpy as jnp
import numpy as np

from agents.algos import make_agent
from agents.errors import UsageError
from agents.replay import buffer as rb
from agents.training.evaluation import lanes_for
from agents.training.loop import chunk_steps

# The device memory a run may plan for: XLA's scratch space and orbax's host copy take the rest.
HEADROOM = 0.8


class MemoryBudgetError(UsageError, MemoryError):
    """The run's estimated memory exceeds what the device has: a config error, told before compiling."""


def _nbytes(tree) -> int:
    return int(sum(int(np.prod(x.shape)) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(tree)))


def _sizes(env):
    return env.observation_size, env.goal_size, env.action_size, env.episode_length


def _f32(*shape):
    return jax.ShapeDtypeStruct(shape, jnp.float32)


def buffer_shapes(cfg, env):
    """ShapeDtypeStructs of one seed's replay buffer, exactly as ``agents.replay.buffer.init`` makes it."""
    o, g, a, t = _sizes(env)
    tc = cfg.train
    return jax.eval_shape(lambda: rb.init(tc.buffer_size, tc.num_envs, t, o, g, a))


def estimate_bytes(cfg, env, spec) -> Dict[str, Any]:
    """Bytes (``env``: single or ``VecEnv``): buffer, env_state, agent_state, working_set, per_seed, num_seeds,
    total, bytes_per_buffer_row, buffer_rows."""
    tc = cfg.train
    buf = buffer_shapes(cfg, env)
    buffer_bytes = _nbytes(buf)
    rows = int(buf.length.shape[0])
    base_env = getattr(env, "env", env)
    envs = tc.num_envs
    if tc.evaluation == "overlap":  # the evaluation's lanes in flight hold episodes too
        envs += lanes_for(chunk_steps(tc), base_env.episode_length) * tc.eval_episodes
    keys = jax.ShapeDtypeStruct((envs, 2), jnp.uint32)
    env_bytes = _nbytes(jax.eval_shape(jax.vmap(base_env.reset), keys))
    agent = make_agent(cfg.agent)
    state = jax.eval_shape(lambda k: agent.init(k, spec), jax.ShapeDtypeStruct((2,), jnp.uint32))
    agent_bytes = _nbytes(state)
    # a gradient step: the HER batch and, for the actor and every critic pass, each layer's activations and grads
    b = tc.batch_size
    batch = b * (2 * spec.obs_size + spec.action_size + 8) * 4
    width = sum(cfg.agent.hidden_sizes) + spec.obs_size + spec.action_size
    q = jax.eval_shape(agent.q_values, state, _f32(b, spec.obs_size), _f32(b, spec.action_size))  # (N, B[, M])
    critics, outputs = q.shape[0], int(np.prod(q.shape[2:], dtype=int))
    activations = 3 * b * width * 4 * (1 + 2 * critics) + 4 * b * outputs * critics * 4 * 4
    work = batch + activations
    per_seed = buffer_bytes + env_bytes + agent_bytes + work
    return {
        "buffer": buffer_bytes,
        "env_state": env_bytes,
        "agent_state": agent_bytes,
        "working_set": work,
        "per_seed": per_seed,
        "num_seeds": tc.num_seeds,
        "total": per_seed * tc.num_seeds,
        "bytes_per_buffer_row": buffer_bytes // max(rows, 1),
        "buffer_rows": rows,
    }


def device_memory_bytes(device=None) -> Optional[int]:
    """Memory a run may use on ``device``: its allocator limit (GPU), else the host's available RAM."""
    device = device or jax.devices()[0]
    try:
        stats = device.memory_stats()
    except Exception:  # some backends do not implement it
        stats = None
    if stats and stats.get("bytes_limit"):
        return int(stats["bytes_limit"]) - int(stats.get("bytes_in_use", 0))
    try:
        with open("/proc/meminfo") as f:
            info = {l.split(":")[0]: int(l.split()[1]) * 1024 for l in f if ":" in l}
        if "MemAvailable" in info:
            return info["MemAvailable"]
        if "MemTotal" in info:
            return info["MemTotal"]
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def _gib(n: float) -> str:
    return f"{n / 2**30:.2f} GiB"


def check_fits(cfg, env, spec, limit_bytes: Optional[int] = None) -> Dict[str, Any]:
    """The estimate with ``limit`` and ``budget``; MemoryBudgetError unless it fits ``HEADROOM`` of the memory."""
    est = estimate_bytes(cfg, env, spec)
    limit = device_memory_bytes() if limit_bytes is None else int(limit_bytes)
    est["limit"] = limit
    if limit is None:
        return est
    budget = int(limit * HEADROOM)
    est["budget"] = budget
    if est["total"] <= budget:
        return est
    tc = cfg.train
    n, s = tc.num_seeds, est["num_seeds"]
    t = env.episode_length
    other = est["per_seed"] - est["buffer"]
    rows_fit = (budget // n - other) // max(est["bytes_per_buffer_row"], 1)
    per_slot = int(rows_fit // tc.num_envs)
    fit_buffer = per_slot * tc.num_envs * t
    min_buffer = max(tc.batch_size, 2 * tc.num_envs * t)
    seeds_fit = int(budget // est["per_seed"])
    where = f"{jax.devices()[0].platform} device" if limit_bytes is None else "given limit"
    lines = [
        f"the run needs about {_gib(est['total'])} ({s} seed(s) x {_gib(est['per_seed'])}: replay buffer "
        f"{_gib(est['buffer'])}, agent {_gib(est['agent_state'])}, env states {_gib(est['env_state'])}, "
        f"batch/activations {_gib(est['working_set'])}) but {int(HEADROOM * 100)}% of the {where}'s "
        f"{_gib(limit)} is {_gib(budget)}."
    ]
    if fit_buffer >= min_buffer:
        lines.append(
            f"train.buffer_size={tc.buffer_size} is too large: train.buffer_size={fit_buffer} or less fits "
            f"with train.num_seeds={n}"
        )
    else:
        lines.append(
            f"train.buffer_size={tc.buffer_size} cannot shrink enough with train.num_seeds={n} "
            f"(its minimum here is {min_buffer})"
        )
    if n > 1 or seeds_fit < 1:
        if seeds_fit >= 1:
            lines.append(f"or train.num_seeds={n} is too many: train.num_seeds={seeds_fit} fits with this buffer")
        else:
            lines.append(f"train.num_seeds={n}: not even one seed fits with train.buffer_size={tc.buffer_size}")
    raise MemoryBudgetError("; ".join(lines))
