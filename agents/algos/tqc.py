"""TQC (report section 5.3): N distributional critics x M quantiles, truncated pooled targets. Critic loss
(Kuznetsov et al. 2020, reference `quantile_huber_loss_f`, kappa = 1) for quantiles theta (B, N, M), atoms y (B, K):

    u_{b,n,m,i} = y_{b,i} - theta_{b,n,m}
    tau_m       = (2m + 1) / (2M),  m = 0..M-1
    L_kappa(u)  = u^2 / 2 if |u| <= kappa else kappa (|u| - kappa / 2)
    loss        = mean over (b, n, m, i) of |tau_m - 1{u < 0}| * L_kappa(u) / kappa,  K = (M - drop) * N"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from agents.algos import common
from agents.algos.types import AgentState
from agents.config import AgentConfig


def truncated_target_atoms(next_quantiles: jax.Array, drop_per_critic: int) -> jax.Array:
    """(B, N, M) -> the pooled atoms sorted ascending without the largest drop_per_critic * N: (B, (M - drop) * N)."""
    b, n, m = next_quantiles.shape
    atoms = jnp.sort(jnp.reshape(next_quantiles, (b, n * m)), axis=-1)  # (B, N*M)
    return atoms[:, : n * m - drop_per_critic * n]


def critic_target(
    reward: jax.Array, discount: jax.Array, atoms: jax.Array, next_log_prob: jax.Array, alpha: jax.Array, gamma: float
) -> jax.Array:
    """Eq. (13): y_i = r + gamma (1 - d) (z_i - alpha log pi(a'|s')). atoms (B, K); others (B,) -> (B, K)."""
    return common.td_target(reward, discount, atoms, gamma, next_log_prob, alpha)


def quantile_huber_loss(pred: jax.Array, target: jax.Array, kappa: float) -> jax.Array:
    """Quantile Huber loss of the module docstring. pred (B, N, M), target (B, K) -> scalar."""
    m = pred.shape[-1]
    tau = (2.0 * jnp.arange(m, dtype=pred.dtype) + 1.0) / (2.0 * m)  # (M,)
    u = jax.lax.stop_gradient(target)[:, None, None, :] - pred[..., None]  # (B, N, M, K)
    abs_u = jnp.abs(u)
    huber = jnp.where(abs_u <= kappa, 0.5 * jnp.square(u), kappa * (abs_u - 0.5 * kappa)) / kappa
    weight = jnp.abs(tau[None, None, :, None] - (u < 0).astype(pred.dtype))
    return jnp.mean(weight * huber)


def actor_loss(quantiles: jax.Array, log_prob: jax.Array, alpha: jax.Array) -> jax.Array:
    """Eq. (14): mean_B (alpha log pi(a|s) - mean over all N*M quantiles). (B, N, M), (B,)."""
    return jnp.mean(jax.lax.stop_gradient(alpha) * log_prob - jnp.mean(quantiles, axis=(1, 2)))


def networks(cfg: AgentConfig, spec, grad_rows=None):
    """SAC's tanh-Gaussian actor; n_critics critics of n_quantiles outputs each, (N, B, M)."""
    return common.gaussian_networks(cfg, spec, cfg.n_quantiles, grad_rows)


def algorithm(cfg: AgentConfig) -> common.Algorithm:
    """TQC's target and losses on the (N, B, M) critic output (the truncation and Huber threshold from cfg)."""

    def target(state: AgentState, next_quantiles: jax.Array, next_log_prob: jax.Array, reward, discount):
        """Eq. (13) of the target critics' quantiles (N, B, M) at (s', a'), a' ~ pi(.|s'). (B, K)."""
        atoms = truncated_target_atoms(jnp.moveaxis(next_quantiles, 0, 1), cfg.top_quantiles_to_drop)
        alpha = jnp.exp(state.log_alpha)
        return critic_target(reward, discount, atoms, next_log_prob, alpha, state.hparams["gamma"])

    return common.Algorithm(
        networks=networks,
        act=common.gaussian_act,
        policy=common.gaussian_policy,
        next_action=common.gaussian_next_action,
        target=target,
        pi_action=common.gaussian_pi_action,
        actions=common.gaussian_actions,
        critic_loss=lambda q, y: quantile_huber_loss(jnp.moveaxis(q, 0, 1), y, cfg.huber_kappa),
        pi_loss=lambda q, logp, alpha: actor_loss(jnp.moveaxis(q, 0, 1), logp, alpha),
    )
