"""DDPG (report section 5.1): one critic, deterministic tanh actor, Gaussian exploration."""

from __future__ import annotations

from typing import Dict, Tuple

import jax
import jax.numpy as jnp
import optax

from agents import common, normalizer
from agents.networks import CriticEnsemble, DeterministicActor
from agents.types import AgentConfig, AgentState, Spec, Transition, default_hparams


# ----------------------------------------------------------------------------- losses


def critic_target(reward: jax.Array, discount: jax.Array, next_q: jax.Array, gamma: float) -> jax.Array:
    """Eq. (6): y = r + gamma * (1 - d) * Q_targ(s', mu_targ(s')); discount = 1 - d. All (B,)."""
    return reward + gamma * discount * next_q


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Eq. (5): mean over the batch of (Q(s, a) - y)^2; the target is not differentiated. (B,), (B,)."""
    return jnp.mean(jnp.square(q - jax.lax.stop_gradient(target)))


def actor_loss(q: jax.Array) -> jax.Array:
    """Eq. (7): -mean Q(s, mu(s)). (B,)."""
    return -jnp.mean(q)


# ----------------------------------------------------------------------------- agent


def networks(cfg: AgentConfig, spec: Spec):
    """(actor, critic) modules; the critic is a 1-member ensemble with output (1, B)."""
    return DeterministicActor(cfg.hidden_sizes, spec.action_size), CriticEnsemble(cfg.hidden_sizes, 1)


def init(key: jax.Array, spec: Spec, cfg: AgentConfig) -> AgentState:
    """Random actor/critic, target copies, Adam states, empty normalizer."""
    actor_key, critic_key = jax.random.split(key)
    actor, critic = networks(cfg, spec)
    obs = jnp.zeros((1, spec.obs_size), jnp.float32)
    action = jnp.zeros((1, spec.action_size), jnp.float32)
    actor_params = actor.init(actor_key, obs)
    critic_params = critic.init(critic_key, obs, action)
    return AgentState(
        actor_params=actor_params,
        critic_params=critic_params,
        target_actor_params=common.copy_tree(actor_params),
        target_critic_params=common.copy_tree(critic_params),
        actor_opt_state=common.make_optimizer(cfg.actor_lr, cfg).init(actor_params),
        critic_opt_state=common.make_optimizer(cfg.critic_lr, cfg).init(critic_params),
        log_alpha=None,
        alpha_opt_state=None,
        normalizer=normalizer.init(spec.obs_size),
        step=jnp.zeros((), jnp.int32),
        hparams=default_hparams(cfg),
        spec=spec,
    )


def act(state: AgentState, obs: jax.Array, key: jax.Array, deterministic, cfg: AgentConfig) -> jax.Array:
    """mu(s), or clip(mu(s) + N(0, sigma^2), -1, 1) (eq. 8) when not deterministic. (..., A)."""
    actor, _ = networks(cfg, state.spec)
    mu = actor.apply(state.actor_params, common.normalize_input(state.normalizer, obs, cfg))
    noise = state.hparams["exploration_noise"] * jax.random.normal(key, mu.shape, mu.dtype)
    return jnp.where(deterministic, mu, jnp.clip(mu + noise, -1.0, 1.0))


def td_target(state: AgentState, next_obs: jax.Array, reward: jax.Array, discount: jax.Array,
              cfg: AgentConfig) -> jax.Array:
    """Eq. (6) from the target networks; next_obs already normalised. (B,)."""
    actor, critic = networks(cfg, state.spec)
    next_action = actor.apply(state.target_actor_params, next_obs)
    next_q = critic.apply(state.target_critic_params, next_obs, next_action)[0]  # (B,)
    return critic_target(reward, discount, next_q, state.hparams["gamma"])


def update(state: AgentState, batch: Transition, key: jax.Array, cfg: AgentConfig
           ) -> Tuple[AgentState, Dict[str, jax.Array]]:
    """Normaliser merge, critic step, actor step (every policy_delay), Polyak of both targets."""
    del key  # DDPG's update draws no randomness; the argument keeps one signature for all agents
    actor, critic = networks(cfg, state.spec)
    stats, obs, next_obs = common.preprocess(state, batch, cfg)

    # critic step, eq. (5)-(6)
    target = td_target(state, next_obs, batch.reward, batch.discount, cfg)

    def critic_loss_fn(params):
        q = critic.apply(params, obs, batch.action)[0]  # (B,)
        return critic_loss(q, target), q

    (c_loss, q), c_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(state.critic_params)
    hp = state.hparams
    critic_opt = common.make_optimizer(hp["critic_lr"], cfg)
    critic_params, critic_opt_state = common.apply_gradients(
        critic_opt, state.critic_params, state.critic_opt_state, c_grads, cfg.axis_name)

    # actor step, eq. (7), against the updated critic
    def actor_loss_fn(params):
        return actor_loss(critic.apply(critic_params, obs, actor.apply(params, obs))[0])

    a_loss, a_grads = jax.value_and_grad(actor_loss_fn)(state.actor_params)
    actor_opt = common.make_optimizer(hp["actor_lr"], cfg)
    actor_params, actor_opt_state = common.apply_gradients(
        actor_opt, state.actor_params, state.actor_opt_state, a_grads, cfg.axis_name)
    if cfg.policy_delay > 1:
        do_actor = state.step % cfg.policy_delay == 0
        actor_params, actor_opt_state = common.select_tree(
            do_actor, (actor_params, actor_opt_state), (state.actor_params, state.actor_opt_state))

    new_state = state.replace(
        actor_params=actor_params,
        critic_params=critic_params,
        target_actor_params=common.polyak(state.target_actor_params, actor_params, hp["tau"]),
        target_critic_params=common.polyak(state.target_critic_params, critic_params, hp["tau"]),
        actor_opt_state=actor_opt_state,
        critic_opt_state=critic_opt_state,
        normalizer=stats,
        step=state.step + 1,
    )
    metrics = common.metrics_dict(
        critic_loss=c_loss, actor_loss=a_loss, q_mean=jnp.mean(q), target_mean=jnp.mean(target),
        critic_grad_norm=optax.tree.norm(c_grads), actor_grad_norm=optax.tree.norm(a_grads))
    return new_state, metrics
