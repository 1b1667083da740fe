"""DDPG (report section 5.1): one critic, deterministic tanh actor, Gaussian exploration; only the losses
and the target (agents.algos.common's update, no entropy coefficient, a Polyak-averaged target actor)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from agents.algos import common
from agents.algos.networks import CriticEnsemble, DeterministicActor
from agents.algos.types import AgentState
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


def networks(cfg: AgentConfig, spec):
    """(actor, critic) modules; the critic is a 1-member ensemble with output (1, B)."""
    return DeterministicActor(cfg.hidden_sizes, spec.action_size), CriticEnsemble(cfg.hidden_sizes, 1)


def act(state: AgentState, obs: jax.Array, key: jax.Array, deterministic, cfg: AgentConfig) -> jax.Array:
    """mu(s), or clip(mu(s) + N(0, sigma^2), -1, 1) (eq. 8) when not deterministic. (..., A)."""
    actor, _ = networks(cfg, state.spec)
    mu = actor.apply(state.actor_params, common.normalize_input(state.normalizer, obs, cfg))
    noise = state.hparams["exploration_noise"] * jax.random.normal(key, mu.shape, mu.dtype)
    return jnp.where(deterministic, mu, jnp.clip(mu + noise, -1.0, 1.0))


def td_target(
    state: AgentState, next_obs: jax.Array, reward: jax.Array, discount: jax.Array, key: jax.Array, cfg: AgentConfig
) -> jax.Array:
    """Eq. (6) from the target networks; next_obs already normalised; ``key`` unused. (B,)."""
    del key
    actor, critic = networks(cfg, state.spec)
    next_action = actor.apply(state.target_actor_params, next_obs)
    next_q = critic.apply(state.target_critic_params, next_obs, next_action)[0]  # (B,)
    return critic_target(reward, discount, next_q, state.hparams["gamma"])


def _actor_step_loss(actor, params, critic_of, obs, key, alpha):
    """Eq. (7) of mu(s) under the updated critic; no log-probs."""
    del key, alpha
    return actor_loss(critic_of(actor.apply(params, obs))[0]), None


def algorithm(cfg: AgentConfig) -> common.Algorithm:
    """DDPG's target and losses on its one critic."""
    del cfg
    return common.Algorithm(
        networks=networks,
        act=act,
        td_target=td_target,
        critic_loss=critic_loss,
        actor_loss=_actor_step_loss,
        critic_values=lambda out: out[0],
        entropy=False,
        target_actor=True,
    )
