"""SAC (report section 5.2): twin critics, tanh-Gaussian actor, auto-tuned entropy coefficient. Only the
losses and the target; the update, actor and entropy loss are agents.algos.common's, shared with TQC."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from agents.algos import common
from agents.algos.types import AgentState
from agents.config import AgentConfig


def critic_target(
    reward: jax.Array, discount: jax.Array, next_q: jax.Array, next_log_prob: jax.Array, alpha: jax.Array, gamma: float
) -> jax.Array:
    """Eq. (10): y = r + gamma (1 - d) (min_j Q_targ_j(s', a') - alpha log pi(a'|s')).
    next_q (N, B); reward, discount (= 1 - d), next_log_prob (B,); alpha scalar -> (B,)."""
    return common.td_target(reward, discount, jnp.min(next_q, axis=0), gamma, next_log_prob, alpha)


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Eq. (9) summed over critics: sum_i mean_B (Q_i(s, a) - y)^2. q (N, B), target (B,)."""
    err = q - jax.lax.stop_gradient(target)[None, :]
    return jnp.sum(jnp.mean(jnp.square(err), axis=-1))


def actor_loss(q: jax.Array, log_prob: jax.Array, alpha: jax.Array) -> jax.Array:
    """Eq. (11): mean_B (alpha log pi(a|s) - min_i Q_i(s, a)). q (N, B), log_prob (B,); alpha not trained."""
    return jnp.mean(jax.lax.stop_gradient(alpha) * log_prob - jnp.min(q, axis=0))


def networks(cfg: AgentConfig, spec, grad_rows=None):
    """(actor, critic): tanh-Gaussian actor; n_critics-member ensemble of scalar critics, (N, B)."""
    return common.gaussian_networks(cfg, spec, None, grad_rows)


def target(state: AgentState, next_q: jax.Array, next_log_prob: jax.Array, reward, discount) -> jax.Array:
    """Eq. (10) of the target critics' values next_q (N, B) at (s', a'), a' ~ pi(.|s'). (B,)."""
    return critic_target(reward, discount, next_q, next_log_prob, jnp.exp(state.log_alpha), state.hparams["gamma"])


def algorithm(cfg: AgentConfig) -> common.Algorithm:
    """SAC's target and losses."""
    return common.Algorithm(
        networks=networks,
        act=common.gaussian_act,
        policy=common.gaussian_policy,
        next_action=common.gaussian_next_action,
        target=target,
        pi_action=common.gaussian_pi_action,
        actions=common.gaussian_actions,
        critic_loss=critic_loss,
        pi_loss=actor_loss,
    )
