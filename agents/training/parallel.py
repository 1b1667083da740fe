"""The loop's functions over seeds on a device set (``over_devices``): on one device vmapped (``seed_verbs``), on
several data-parallel with ``jax.shard_map`` (``sharded_verbs``): each device its share of the envs and the buffer
(``per_device``), parameters replicated; gradients averaged (``pmean`` over ``"dp"``) and the global batch
(``batch_size``) merged into the normaliser, so parameters stay identical."""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import jax
import jax.numpy as jnp
from jax.sharding import NamedSharding, SingleDeviceSharding
from jax.sharding import PartitionSpec as P

from agents.config import TrainConfig
from agents.training.loop import Trainer
from fieldcheck import fail

AXIS = "dp"
SUMMED = (
    "train_episodes",
    "nonfinite_episodes",
    "nonfinite_actions",
    "physics_overflows",
    "nonfinite_params",
    "env_steps",
    "buffer_size",
)


def per_device(c: TrainConfig, n: int) -> TrainConfig:
    """The train settings of one of ``n`` data-parallel devices (the same global gradient steps per vector step);
    ValueError naming a setting that does not split evenly."""
    for key in ("num_envs", "batch_size", "eval_episodes", "stop_confirm_episodes"):
        if getattr(c, key) % n:
            fail(f"train.{key}", getattr(c, key), f"with {n} devices it must be divisible by {n}")
    return dataclasses.replace(
        c,
        num_envs=c.num_envs // n,
        batch_size=c.batch_size // n,
        buffer_size=c.buffer_size // n,
        eval_episodes=c.eval_episodes // n,
        stop_confirm_episodes=c.stop_confirm_episodes // n,
        learning_starts=math.ceil(c.learning_starts / n),
        eval_every=max(1, c.eval_every // n),
        num_devices=1,
        updates_per_env_step=c.updates_per_env_step * n,
    )


def _squeeze(tree):
    return jax.tree.map(lambda x: x[0], tree)


def _expand(tree):
    return jax.tree.map(lambda x: x[None], tree)


def over_devices(trainer: Trainer, mesh, prepare: Callable = lambda ts: ts) -> Trainer:
    """``trainer`` (one seed's loop on one device: ``per_device`` settings, and on several devices an agent with
    ``axis_name=AXIS``) over (S,) seeds on ``mesh``'s devices (axis ``AXIS``; an AbstractMesh, of their count
    alone, for shapes): the same calls and shapes on one device or many; ``prepare`` edits the state init makes
    (the per-seed sweeps)."""
    return seed_verbs(trainer, prepare) if mesh.size == 1 else sharded_verbs(trainer, mesh, prepare)


def state_sharding(mesh):
    """How ``over_devices``' init lays out every TrainState leaf on ``mesh``: on its one device, or each leaf's
    leading (D,) axis over the devices."""
    return SingleDeviceSharding(mesh.devices.flat[0]) if mesh.size == 1 else NamedSharding(mesh, P(AXIS))


def seed_verbs(trainer: Trainer, prepare: Callable) -> Trainer:
    """``trainer`` vmapped over seeds on one device: keys (S, 2), TrainState and metrics (S, ...), the chunk index
    shared."""
    return trainer._replace(
        init=lambda keys: prepare(jax.vmap(trainer.init)(keys)),
        prefill=jax.vmap(trainer.prefill),
        train_chunk=jax.vmap(trainer.train_chunk, in_axes=(0, 0, None)),
        drain=None if trainer.drain is None else jax.vmap(trainer.drain),
        evaluate=jax.vmap(trainer.evaluate),
        confirm=jax.vmap(trainer.confirm),
    )


def sharded_verbs(trainer: Trainer, mesh, prepare: Callable) -> Trainer:
    """``trainer`` sharded over ``mesh``'s D devices, vmapped over seeds: keys (S, 2), TrainState (D, S, ...),
    metrics combined over the devices ((S, ...) as on one device). Each device evaluates its share of the episodes
    from the evaluation key folded with its index."""
    n, by_device = mesh.size, state_sharding(mesh)

    def sharded(f, nargs=1):
        return jax.shard_map(
            lambda *a: _expand(f(*_squeeze(a))),
            mesh=mesh,
            in_specs=(P(AXIS),) * nargs,
            out_specs=P(AXIS),
            check_vma=False,
        )

    def spread(keys):  # (S, 2) -> (D, S, 2): the same on every device; each folds its index in
        return jnp.broadcast_to(keys, (n,) + keys.shape)

    def init_one(key):
        ts = trainer.init(key)  # agent parameters: the same key, so the same on every device
        idx = jax.lax.axis_index(AXIS)
        env_key = jax.random.fold_in(jax.random.fold_in(key, 7919), idx)
        return ts.replace(env=trainer.venv.reset(env_key), key=jax.random.fold_in(ts.key, idx))

    def init(keys):  # every leaf sharded over its device axis (swept values are constants XLA would replicate)
        ts = prepare(sharded(jax.vmap(init_one))(spread(keys)))
        return jax.tree.map(lambda x: jax.lax.with_sharding_constraint(x, by_device), ts)

    def train_chunk(ts, keys, chunk):
        def on_device(t, k, c):  # t, k: this device's (S, ...); c: the chunk index, ()
            idx = jax.lax.axis_index(AXIS)
            return jax.vmap(lambda t1, k1: trainer.train_chunk(t1, jax.random.fold_in(k1, idx), c))(t, k)

        c = jnp.broadcast_to(jnp.asarray(chunk, jnp.int32), (n,))
        ts, m, ev = sharded(on_device, nargs=3)(ts, spread(keys), c)
        return ts, combine_metrics(m), combine_metrics(ev)

    def on_devices(evaluate):
        def one(a, k):
            return evaluate(a, jax.random.fold_in(k, jax.lax.axis_index(AXIS)))

        return lambda agent_state, keys: combine_metrics(sharded(jax.vmap(one), nargs=2)(agent_state, spread(keys)))

    drain = None if trainer.drain is None else lambda ts: combine_metrics(sharded(jax.vmap(trainer.drain))(ts))
    return trainer._replace(
        init=init,
        prefill=sharded(jax.vmap(trainer.prefill)),
        train_chunk=train_chunk,
        drain=drain,
        evaluate=on_devices(trainer.evaluate),
        confirm=on_devices(trainer.confirm),
    )


def combine_metrics(m: dict) -> dict:
    """(D, S, ...) per-device metrics -> (S, ...) global ones: counts summed, the evaluation's chunk as it is (the
    same on every device), the rest averaged."""
    if m is None:
        return None
    out = {}
    for k, v in m.items():
        if k == "eval_chunk":
            out[k] = v[0]
        elif k in SUMMED:
            out[k] = jnp.sum(v, axis=0)
        elif k == "train_success":
            eps = jnp.maximum(jnp.sum(m["train_episodes"], 0), 1.0)
            out[k] = jnp.sum(v * m["train_episodes"], 0) / eps
        else:
            out[k] = jnp.mean(v, axis=0)
    return out
