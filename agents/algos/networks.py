"""flax.linen networks: MLP actors (deterministic / tanh-Gaussian) and critic ensembles."""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import flax.linen as nn
import jax
import jax.numpy as jnp

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


class MLP(nn.Module):
    """ReLU hidden layers, linear output."""

    hidden_sizes: Sequence[int]
    out_size: int

    @nn.compact
    def __call__(self, x):
        for h in self.hidden_sizes:
            x = nn.relu(nn.Dense(h)(x))
        return nn.Dense(self.out_size)(x)


class DeterministicActor(nn.Module):
    """DDPG policy mu(s) = tanh(MLP(s)), in [-1, 1]."""

    hidden_sizes: Sequence[int]
    action_size: int

    @nn.compact
    def __call__(self, obs):  # (..., obs_size) -> (..., A)
        return jnp.tanh(MLP(self.hidden_sizes, self.action_size)(obs))


class GaussianActor(nn.Module):
    """SAC/TQC policy head: mean and clipped log std of the pre-tanh Gaussian."""

    hidden_sizes: Sequence[int]
    action_size: int
    log_std_min: float
    log_std_max: float

    @nn.compact
    def __call__(self, obs):  # (..., obs_size) -> ((..., A), (..., A))
        out = MLP(self.hidden_sizes, 2 * self.action_size)(obs)
        mean, log_std = jnp.split(out, 2, axis=-1)
        return mean, jnp.clip(log_std, self.log_std_min, self.log_std_max)


class QNetwork(nn.Module):
    """Q(s, a): scalar (n_outputs None) or M quantiles (n_outputs = M)."""

    hidden_sizes: Sequence[int]
    n_outputs: Optional[int] = None

    @nn.compact
    def __call__(self, obs, action):
        x = jnp.concatenate([obs, action], axis=-1)
        out = MLP(self.hidden_sizes, 1 if self.n_outputs is None else self.n_outputs)(x)
        return out[..., 0] if self.n_outputs is None else out  # (B,) or (B, M)


class CriticEnsemble(nn.Module):
    """n independent critics in one module (nn.vmap over parameters): (n, B) or (n, B, M)."""

    hidden_sizes: Sequence[int]
    n_critics: int
    n_outputs: Optional[int] = None

    @nn.compact
    def __call__(self, obs, action):
        ensemble = nn.vmap(
            QNetwork,
            variable_axes={"params": 0},
            split_rngs={"params": True},
            in_axes=None,
            out_axes=0,
            axis_size=self.n_critics,
        )
        return ensemble(self.hidden_sizes, self.n_outputs)(obs, action)


def tanh_log_det_jacobian(pre_tanh: jax.Array) -> jax.Array:
    """log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), stable for large |u|; elementwise."""
    return 2.0 * (math.log(2.0) - pre_tanh - jax.nn.softplus(-2.0 * pre_tanh))


def tanh_gaussian_log_prob(pre_tanh: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """log pi(tanh(u)), u ~ N(mean, exp(log_std)^2): Gaussian log density - tanh Jacobian, (..., A) -> (...,)."""
    z = (pre_tanh - mean) * jnp.exp(-log_std)
    gauss = -0.5 * jnp.square(z) - log_std - _HALF_LOG_2PI
    return jnp.sum(gauss - tanh_log_det_jacobian(pre_tanh), axis=-1)


def sample_tanh_gaussian(key: jax.Array, mean: jax.Array, log_std: jax.Array) -> Tuple[jax.Array, jax.Array]:
    """Reparameterised sample a = tanh(mean + std * eps) and its log-prob: ((..., A), (...,))."""
    eps = jax.random.normal(key, mean.shape, mean.dtype)
    pre_tanh = mean + jnp.exp(log_std) * eps
    return jnp.tanh(pre_tanh), tanh_gaussian_log_prob(pre_tanh, mean, log_std)
