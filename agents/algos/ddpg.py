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
    return reward + gamma * discount * next_q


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


def next_action(state: AgentState, actor, next_obs: jax.Array, key: jax.Array):
    """The TD target's a' = mu_targ(s') of the target actor (deterministic: ``key`` unused), no log-prob."""
    del key
    return actor.apply(state.target_actor_params, next_obs), None


def target(state: AgentState, next_q: jax.Array, next_log_prob, reward: jax.Array, discount: jax.Array):
    """Eq. (6) of the target critic's value next_q (1, B) at (s', mu_targ(s')). (B,)."""
    del next_log_prob  # None: a deterministic target action
    return critic_target(reward, discount, next_q[0], state.hparams["gamma"])


def pi_action(actor, params, obs: jax.Array, key: jax.Array):
    """mu(s), differentiable; no log-prob (``key`` unused)."""
    del key
    return actor.apply(params, obs), None


def actions(state: AgentState, actor, params, obs, next_obs, actor_key, target_key):
    """(mu(s), None) and (mu_targ(s'), None): two networks, two forwards."""
    return pi_action(actor, params, obs, actor_key), next_action(state, actor, next_obs, target_key)


def pi_loss(q: jax.Array, log_prob, alpha) -> jax.Array:
    """Eq. (7) of the critic's value q (1, B) at (s, mu(s)); no entropy term (log_prob and alpha are None)."""
    del log_prob, alpha
    return actor_loss(q[0])


def algorithm(cfg: AgentConfig) -> common.Algorithm:
    """DDPG's target and losses on its one critic."""
    del cfg
    return common.Algorithm(
        networks=networks,
        act=act,
        policy=policy,
        next_action=next_action,
        target=target,
        pi_action=pi_action,
        actions=actions,
        critic_loss=critic_loss,
        pi_loss=pi_loss,
        critic_values=lambda out: out[0],
        entropy=False,
        target_actor=True,
    )
