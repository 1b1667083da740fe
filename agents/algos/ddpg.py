"""DDPG (report section 5.1): one critic, deterministic tanh actor, Gaussian exploration; only the losses
and the target (agents.algos.common's update, no entropy coefficient, a Polyak-averaged target actor)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from agents.algos import common
from agents.algos.networks import CriticEnsemble, DeterministicActor
from agents.algos.types import AgentState, PolicyParams
from agents.config import AgentConfig


def critic_target(reward: jax.Array, discount: jax.Array, next_q: jax.Array, gamma: float) -> jax.Array:
    """Eq. (6): y = r + gamma * (1 - d) * Q_targ(s', mu_targ(s')); discount = 1 - d. All (B,)."""
    return common.td_target(reward, discount, next_q, gamma)


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Eq. (5): mean over the batch of (Q(s, a) - y)^2; the target is not differentiated. (B,), (B,)."""
    return jnp.mean(jnp.square(q - jax.lax.stop_gradient(target)))


def actor_loss(q: jax.Array) -> jax.Array:
    """Eq. (7): -mean Q(s, mu(s)). (B,)."""
    return -jnp.mean(q)


def networks(cfg: AgentConfig, spec, grad_rows=None):
    """(actor, critic) modules; the critic is a 1-member ensemble with output (1, B)."""
    return DeterministicActor(cfg.hidden_sizes, spec.action_size, grad_rows), CriticEnsemble(
        cfg.hidden_sizes, 1, None, grad_rows
    )


def act(state: AgentState, obs: jax.Array, key: jax.Array, deterministic, cfg: AgentConfig) -> jax.Array:
    """mu(s), or clip(mu(s) + N(0, sigma^2), -1, 1) (eq. 8) when not deterministic. (..., A)."""
    actor, _ = networks(cfg, state.spec)
    mu = actor.apply(state.actor_params, common.normalize_input(state.normalizer, obs, cfg))
    noise = state.hparams["exploration_noise"] * jax.random.normal(key, mu.shape, mu.dtype)
    return jnp.where(deterministic, mu, jnp.clip(mu + noise, -1.0, 1.0))


def policy(params: PolicyParams, obs: jax.Array, cfg: AgentConfig) -> jax.Array:
    """The deterministic policy mu(s). (..., A)."""
    actor, _ = networks(cfg, params.spec)
    return actor.apply(params.actor_params, common.normalize_input(params.normalizer, obs, cfg))


def next_action(state: AgentState, actor, next_obs: jax.Array) -> jax.Array:
    """The TD target's a' = mu_targ(s') of the target actor. (B, A)."""
    return actor.apply(state.target_actor_params, next_obs)


def target(state: AgentState, next_q: jax.Array, reward: jax.Array, discount: jax.Array) -> jax.Array:
    """Eq. (6) of the target critic's value next_q (1, B) at (s', mu_targ(s')). (B,)."""
    return critic_target(reward, discount, next_q[0], state.hparams["gamma"])


def pi_action(actor, params, obs: jax.Array) -> jax.Array:
    """mu(s), differentiable. (B, A)."""
    return actor.apply(params, obs)


def pi_loss(q: jax.Array) -> jax.Array:
    """Eq. (7) of the critic's value q (1, B) at (s, mu(s))."""
    return actor_loss(q[0])


def algorithm(cfg: AgentConfig) -> common.Algorithm:
    """DDPG's target and losses on its one critic (no entropy term, no log-probs: ``common.without_entropy``)."""
    del cfg
    td_target, loss = common.without_entropy(target, pi_loss)
    return common.Algorithm(
        networks=networks,
        act=act,
        policy=policy,
        next_action=common.deterministic(next_action),
        target=td_target,
        pi_action=common.deterministic(pi_action),
        actions=common.deterministic_actions(pi_action, next_action),
        critic_loss=critic_loss,
        pi_loss=loss,
        critic_values=lambda out: out[0],
        entropy=False,
        target_actor=True,
    )
