"""Running mean/variance of agent inputs, merged batch by batch (Chan et al.) with the batch weight
w = b / (n + b), so every stored number stays of the data's order in float32. Past COUNT_CAP samples each
batch gets the fixed weight b / (COUNT_CAP + b), an exponential moving average: increments stay representable
in float32 over 1e9 samples (an exact 512 / 1e9 would round away), and no float64 is needed."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

COUNT_CAP = 1e7  # samples (float32 counts integers exactly to 2**24)


@struct.dataclass
class NormalizerState:
    mean: jax.Array  # (D,) f32 running mean
    var: jax.Array  # (D,) f32 running population variance
    count: jax.Array  # () f32 samples merged so far, capped at COUNT_CAP


def init(size: int) -> NormalizerState:
    """Empty statistics: mean 0, var 1, count 0 (the first batch replaces them exactly)."""
    return NormalizerState(
        mean=jnp.zeros((size,), jnp.float32),
        var=jnp.ones((size,), jnp.float32),
        count=jnp.zeros((), jnp.float32),
    )


def update(state: NormalizerState, x: jax.Array, count_cap: float = COUNT_CAP) -> NormalizerState:
    """Merge a batch x (..., D) into the statistics (all leading axes are samples)."""
    x = jnp.reshape(x, (-1, state.mean.shape[-1])).astype(jnp.float32)  # (b, D)
    b = jnp.asarray(x.shape[0], jnp.float32)
    batch_mean = jnp.mean(x, axis=0)
    batch_var = jnp.mean(jnp.square(x - batch_mean), axis=0)
    n = state.count
    w = b / jnp.maximum(n + b, 1.0)
    delta = batch_mean - state.mean
    mean = state.mean + w * delta
    var = (1.0 - w) * state.var + w * batch_var + w * (1.0 - w) * jnp.square(delta)
    count = jnp.minimum(n + b, jnp.float32(count_cap))
    return NormalizerState(mean=mean, var=var, count=count)


def normalize(state: NormalizerState, x: jax.Array, clip: float, *, eps: float, obs_clip: float) -> jax.Array:
    """clip(x, +-obs_clip), then (x - mean) / max(std, eps), then clip to +-clip."""
    x = jnp.clip(x, -obs_clip, obs_clip)
    std = jnp.maximum(jnp.sqrt(state.var), eps)
    return jnp.clip((x - state.mean) / std, -clip, clip)
