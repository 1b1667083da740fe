"""Data-parallel training over local devices with ``jax.shard_map``.

Each device runs its own share of the environments and holds its own share of the replay
buffer; parameters and optimizer states are replicated; every gradient step averages the
gradients over devices (``pmean`` on the mesh axis ``"dp"``) and merges the whole global batch
into the input normalizer, so the parameters stay identical on all devices. The global batch
is ``batch_size`` (``batch_size / D`` per device) and the update-to-data ratio is unchanged.

Multi-host: call ``jax.distributed.initialize()`` before building (``init_distributed``); the
mesh then spans every process's devices and the same code runs on each host.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Sequence

import jax
import jax.numpy as jnp
from jax.sharding import Mesh, PartitionSpec as P

from agents.config import TrainConfig, per_device
from agents.replay.loop import make_train

AXIS = "dp"
SUMMED = ("train_episodes", "nonfinite_episodes", "nonfinite_actions", "nonfinite_params", "env_steps", "buffer_size")


class ParallelTrainer(NamedTuple):
    init: Callable  # (keys (S, 2)) -> state with leading (D, S) axes
    prefill: Callable
    train_chunk: Callable  # state -> (state, metrics (D, S))
    evaluate: Callable  # (agent (D, S), keys (S, 2)) -> metrics (D, S)
    mesh: Mesh
    trainer: Any  # the per-device agents.replay.loop.Trainer (its venv and spec)


def init_distributed(**kwargs) -> None:
    """Multi-host start: ``jax.distributed.initialize`` (coordinator address etc. from the
    cluster environment, e.g. SLURM, or from kwargs). Call before any other JAX work."""
    jax.distributed.initialize(**kwargs)


def _squeeze(tree):
    return jax.tree.map(lambda x: x[0], tree)


def _expand(tree):
    return jax.tree.map(lambda x: x[None], tree)


def make_parallel_train(cfg: TrainConfig, env, agent, devices: Sequence[Any] | None = None) -> ParallelTrainer:
    """The loop of ``agents.replay.loop`` sharded over ``devices`` (default: all local ones),
    vmapped over seeds on each; the per-device sizes are ``agents.config.per_device``. ``agent``:
    made with ``axis_name=AXIS`` (``agents.algos.make_agent``), so its updates average over devices."""
    devices = list(devices if devices is not None else jax.devices())
    n = len(devices)
    trainer = make_train(per_device(cfg, n), env, agent)
    mesh = Mesh(devices, (AXIS,))

    def sharded(f, nargs=1):
        """shard_map f over the leading device axis of each argument (and of the outputs)."""
        return jax.shard_map(lambda *a: _expand(f(*_squeeze(a))), mesh=mesh,
                             in_specs=(P(AXIS),) * nargs, out_specs=P(AXIS), check_vma=False)

    def init_one(key):
        ts = trainer.init(key)  # agent parameters: the same key, so the same on every device
        idx = jax.lax.axis_index(AXIS)
        env_key = jax.random.fold_in(jax.random.fold_in(key, 7919), idx)
        return ts.replace(env=trainer.venv.reset(env_key), key=jax.random.fold_in(ts.key, idx))

    def init(keys):  # keys (S, 2): the same on every device; the device index is folded in
        return sharded(jax.vmap(init_one))(jnp.broadcast_to(keys, (n,) + keys.shape))

    def prefill(ts):
        return sharded(jax.vmap(trainer.prefill))(ts)

    def train_chunk(ts):
        return sharded(jax.vmap(trainer.train_chunk))(ts)

    def evaluate(agent_state, keys):
        def one(a, k):
            return trainer.evaluate(a, jax.random.fold_in(k, jax.lax.axis_index(AXIS)))
        return sharded(jax.vmap(one), nargs=2)(agent_state, jnp.broadcast_to(keys, (n,) + keys.shape))

    return ParallelTrainer(init, prefill, train_chunk, evaluate, mesh, trainer)


def combine_metrics(m: dict) -> dict:
    """(D, S) per-device metrics -> (S,) global ones: counts summed, the rest averaged."""
    out = {}
    for k, v in m.items():
        if k in SUMMED:
            out[k] = jnp.sum(v, axis=0)
        elif k == "train_success":
            eps = jnp.maximum(jnp.sum(m["train_episodes"], 0), 1.0)
            out[k] = jnp.sum(v * m["train_episodes"], 0) / eps
        else:
            out[k] = jnp.mean(v, axis=0)
    return out
