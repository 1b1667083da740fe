"""flax.linen networks: MLP actors (deterministic / tanh-Gaussian) and critic ensembles, on a ``Dense`` layer of
nn.Dense's parameters whose weight gradient can come from the first rows of a batch alone (``grad_rows``: the
fused update's critic sees both its own batch and the actor's, and learns from its own)."""

from __future__ import annotations

import functools
import math
from typing import Callable, Optional, Sequence, Tuple

import flax.linen as nn
import jax
import jax.numpy as jnp

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def _matmul(x: jax.Array, kernel: jax.Array) -> jax.Array:
    """x (..., K) @ kernel (K, F), as nn.Dense computes it (the matmul precision of the trace applies)."""
    return jax.lax.dot_general(x, kernel, (((x.ndim - 1,), (0,)), ((), ())))


@functools.partial(jax.custom_vjp, nondiff_argnums=(3,))
def dense_rows(x: jax.Array, kernel: jax.Array, bias: jax.Array, rows: int) -> jax.Array:
    """x @ kernel + bias whose kernel and bias gradients come from rows ``[:rows]`` of x (..., R, K) alone; the
    input gradient is every row's."""
    return _matmul(x, kernel) + bias


def _dense_rows_fwd(x, kernel, bias, rows):
    return dense_rows(x, kernel, bias, rows), (x, kernel)


def _dense_rows_bwd(rows, res, g):
    x, kernel = res
    xs, gs = x[..., :rows, :], g[..., :rows, :]
    lead = tuple(range(xs.ndim - 1))
    d_kernel = jax.lax.dot_general(xs, gs, ((lead, lead), ((), ())))  # (K, F)
    return _matmul(g, kernel.T), d_kernel, jnp.sum(gs, axis=lead)


dense_rows.defvjp(_dense_rows_fwd, _dense_rows_bwd)


class Dense(nn.Module):
    """nn.Dense (the same parameters, initialisers and names); ``grad_rows``: see ``dense_rows``."""

    features: int
    grad_rows: Optional[int] = None
    kernel_init: Callable = nn.initializers.lecun_normal()
    bias_init: Callable = nn.initializers.zeros_init()

    @nn.compact
    def __call__(self, x):
        kernel = self.param("kernel", self.kernel_init, (x.shape[-1], self.features), jnp.float32)
        bias = self.param("bias", self.bias_init, (self.features,), jnp.float32)
        if self.grad_rows is not None:
            return dense_rows(x, kernel, bias, self.grad_rows)
        return _matmul(x, kernel) + jnp.reshape(bias, (1,) * (x.ndim - 1) + (-1,))


class MLP(nn.Module):
    """ReLU hidden layers, linear output; ``grad_rows``: the weight gradients of the first rows only (``Dense``)."""

    hidden_sizes: Sequence[int]
    out_size: int
    grad_rows: Optional[int] = None

    @nn.compact
    def __call__(self, x):
        for h in self.hidden_sizes:
            x = nn.relu(Dense(h, self.grad_rows)(x))
        return Dense(self.out_size, self.grad_rows)(x)


class DeterministicActor(nn.Module):
    """DDPG policy mu(s) = tanh(MLP(s)), in [-1, 1]."""

    hidden_sizes: Sequence[int]
    action_size: int
    grad_rows: Optional[int] = None

    @nn.compact
    def __call__(self, obs):  # (..., obs_size) -> (..., A)
        return jnp.tanh(MLP(self.hidden_sizes, self.action_size, self.grad_rows)(obs))


class GaussianActor(nn.Module):
    """SAC/TQC policy head: mean and clipped log std of the pre-tanh Gaussian."""

    hidden_sizes: Sequence[int]
    action_size: int
    log_std_min: float
    log_std_max: float
    grad_rows: Optional[int] = None

    @nn.compact
    def __call__(self, obs):  # (..., obs_size) -> ((..., A), (..., A))
        out = MLP(self.hidden_sizes, 2 * self.action_size, self.grad_rows)(obs)
        mean, log_std = jnp.split(out, 2, axis=-1)
        return mean, jnp.clip(log_std, self.log_std_min, self.log_std_max)


class QNetwork(nn.Module):
    """Q(s, a): scalar (n_outputs None) or M quantiles (n_outputs = M)."""

    hidden_sizes: Sequence[int]
    n_outputs: Optional[int] = None
    grad_rows: Optional[int] = None

    @nn.compact
    def __call__(self, obs, action):
        x = jnp.concatenate([obs, action], axis=-1)
        out = MLP(self.hidden_sizes, 1 if self.n_outputs is None else self.n_outputs, self.grad_rows)(x)
        return out[..., 0] if self.n_outputs is None else out  # (B,) or (B, M)


class CriticEnsemble(nn.Module):
    """n independent critics in one module (nn.vmap over parameters): (n, B) or (n, B, M); ``grad_rows``: their
    parameters learn from the first rows of the batch only (``Dense``)."""

    hidden_sizes: Sequence[int]
    n_critics: int
    n_outputs: Optional[int] = None
    grad_rows: Optional[int] = None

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
        return ensemble(self.hidden_sizes, self.n_outputs, self.grad_rows)(obs, action)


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
