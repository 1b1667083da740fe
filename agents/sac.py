"""SAC (report section 5.2): twin critics, tanh-Gaussian actor, auto-tuned entropy coefficient.

`stochastic_update` is the update skeleton shared with TQC (tqc.py passes its own target,
critic loss and actor loss).
"""

from __future__ import annotations

import math
from typing import Callable, Dict, Optional, Tuple

import jax
import jax.numpy as jnp
import optax

from agents import common, normalizer
from agents.networks import CriticEnsemble, GaussianActor, sample_tanh_gaussian
from agents.types import AgentConfig, AgentState, Spec, Transition, default_hparams, target_entropy


# ----------------------------------------------------------------------------- losses


def critic_target(reward: jax.Array, discount: jax.Array, next_q: jax.Array, next_log_prob: jax.Array,
                  alpha: jax.Array, gamma: float) -> jax.Array:
    """Eq. (10): y = r + gamma (1 - d) (min_j Q_targ_j(s', a') - alpha log pi(a'|s')).

    next_q (N, B); reward, discount (= 1 - d), next_log_prob (B,); alpha scalar -> (B,).
    """
    return reward + gamma * discount * (jnp.min(next_q, axis=0) - alpha * next_log_prob)


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Eq. (9) summed over critics: sum_i mean_B (Q_i(s, a) - y)^2. q (N, B), target (B,)."""
    err = q - jax.lax.stop_gradient(target)[None, :]
    return jnp.sum(jnp.mean(jnp.square(err), axis=-1))


def actor_loss(q: jax.Array, log_prob: jax.Array, alpha: jax.Array) -> jax.Array:
    """Eq. (11): mean_B (alpha log pi(a|s) - min_i Q_i(s, a)). q (N, B), log_prob (B,); alpha not trained."""
    return jnp.mean(jax.lax.stop_gradient(alpha) * log_prob - jnp.min(q, axis=0))


def alpha_loss(log_alpha: jax.Array, log_prob: jax.Array, target_entropy: float) -> jax.Array:
    """-mean_B log_alpha * (log pi(a|s) + target_entropy), log-prob not differentiated."""
    return -jnp.mean(log_alpha * jax.lax.stop_gradient(log_prob + target_entropy))


# ----------------------------------------------------------------------------- agent


def networks(cfg: AgentConfig, spec: Spec, n_quantiles: Optional[int] = None):
    """(actor, critic): tanh-Gaussian actor; n_critics-member ensemble, (N, B) or (N, B, M)."""
    actor = GaussianActor(cfg.hidden_sizes, spec.action_size, cfg.log_std_min, cfg.log_std_max)
    return actor, CriticEnsemble(cfg.hidden_sizes, cfg.n_critics, n_quantiles)


def stochastic_init(key: jax.Array, spec: Spec, cfg: AgentConfig, n_quantiles: Optional[int]) -> AgentState:
    """SAC/TQC initial state (target_actor_params is None)."""
    actor_key, critic_key = jax.random.split(key)
    actor, critic = networks(cfg, spec, n_quantiles)
    obs = jnp.zeros((1, spec.obs_size), jnp.float32)
    action = jnp.zeros((1, spec.action_size), jnp.float32)
    actor_params = actor.init(actor_key, obs)
    critic_params = critic.init(critic_key, obs, action)
    log_alpha = jnp.asarray(math.log(cfg.init_alpha), jnp.float32)
    return AgentState(
        actor_params=actor_params,
        critic_params=critic_params,
        target_actor_params=None,
        target_critic_params=common.copy_tree(critic_params),
        actor_opt_state=common.make_optimizer(cfg.actor_lr, cfg).init(actor_params),
        critic_opt_state=common.make_optimizer(cfg.critic_lr, cfg).init(critic_params),
        log_alpha=log_alpha,
        alpha_opt_state=optax.adam(cfg.alpha_lr).init(log_alpha),
        normalizer=normalizer.init(spec.obs_size),
        step=jnp.zeros((), jnp.int32),
        hparams=default_hparams(cfg),
        spec=spec,
    )


def init(key: jax.Array, spec: Spec, cfg: AgentConfig) -> AgentState:
    """Random actor/twin critics, target critic copy, log_alpha = log(init_alpha), empty normalizer."""
    return stochastic_init(key, spec, cfg, None)


def act(state: AgentState, obs: jax.Array, key: jax.Array, deterministic, cfg: AgentConfig) -> jax.Array:
    """tanh(mean) when deterministic, else a sample tanh(mean + std * eps), plus Gaussian action
    noise of std ``hparams["exploration_noise"]`` (0 by default) clipped to [-1, 1]. (..., A).

    Works for SAC and TQC (the actor is the same)."""
    actor, _ = networks(cfg, state.spec)
    mean, log_std = actor.apply(state.actor_params, common.normalize_input(state.normalizer, obs, cfg))
    sample, _ = sample_tanh_gaussian(key, mean, log_std)
    noise = state.hparams["exploration_noise"] * jax.random.normal(jax.random.fold_in(key, 1), mean.shape, mean.dtype)
    return jnp.where(deterministic, jnp.tanh(mean), jnp.clip(sample + noise, -1.0, 1.0))


def td_target(state: AgentState, next_obs: jax.Array, reward: jax.Array, discount: jax.Array,
              key: jax.Array, cfg: AgentConfig) -> jax.Array:
    """Eq. (10) with a' ~ pi(.|s') from the current actor; next_obs already normalised. (B,)."""
    actor, critic = networks(cfg, state.spec)
    mean, log_std = actor.apply(state.actor_params, next_obs)
    next_action, next_log_prob = sample_tanh_gaussian(key, mean, log_std)
    next_q = critic.apply(state.target_critic_params, next_obs, next_action)  # (N, B)
    return critic_target(reward, discount, next_q, next_log_prob, jnp.exp(state.log_alpha), state.hparams["gamma"])


def stochastic_update(state: AgentState, batch: Transition, key: jax.Array, cfg: AgentConfig, *,
                      n_quantiles: Optional[int], td_target_fn: Callable, critic_loss_fn: Callable,
                      actor_loss_fn: Callable) -> Tuple[AgentState, Dict[str, jax.Array]]:
    """Normaliser merge, critic step, actor step, alpha step (both every policy_delay), Polyak.

    td_target_fn(state, next_obs, reward, discount, key, cfg) -> target
    critic_loss_fn(critic_out, target) -> scalar;  actor_loss_fn(critic_out, log_prob, alpha) -> scalar
    """
    target_key, actor_key = jax.random.split(key)
    actor, critic = networks(cfg, state.spec, n_quantiles)
    stats, obs, next_obs = common.preprocess(state, batch, cfg)
    alpha = jnp.exp(state.log_alpha)

    # critic step
    target = td_target_fn(state, next_obs, batch.reward, batch.discount, target_key, cfg)

    def c_loss_fn(params):
        q = critic.apply(params, obs, batch.action)  # (N, B) or (N, B, M)
        return critic_loss_fn(q, target), q

    (c_loss, q), c_grads = jax.value_and_grad(c_loss_fn, has_aux=True)(state.critic_params)
    hp = state.hparams
    critic_opt = common.make_optimizer(hp["critic_lr"], cfg)
    critic_params, critic_opt_state = common.apply_gradients(
        critic_opt, state.critic_params, state.critic_opt_state, c_grads, cfg.axis_name)

    # actor step against the updated critic (reparameterised sample)
    def a_loss_fn(params):
        mean, log_std = actor.apply(params, obs)
        action, log_prob = sample_tanh_gaussian(actor_key, mean, log_std)
        return actor_loss_fn(critic.apply(critic_params, obs, action), log_prob, alpha), log_prob

    (a_loss, log_prob), a_grads = jax.value_and_grad(a_loss_fn, has_aux=True)(state.actor_params)
    actor_opt = common.make_optimizer(hp["actor_lr"], cfg)
    actor_params, actor_opt_state = common.apply_gradients(
        actor_opt, state.actor_params, state.actor_opt_state, a_grads, cfg.axis_name)

    # alpha step, with the log-probs of the actor step's samples
    ent_target = target_entropy(cfg, state.spec.action_size)
    al_loss, al_grad = jax.value_and_grad(alpha_loss)(state.log_alpha, log_prob, ent_target)
    log_alpha, alpha_opt_state = common.apply_gradients(
        optax.adam(hp["alpha_lr"]), state.log_alpha, state.alpha_opt_state, al_grad, cfg.axis_name)

    if cfg.policy_delay > 1:
        do_actor = state.step % cfg.policy_delay == 0
        actor_params, actor_opt_state, log_alpha, alpha_opt_state = common.select_tree(
            do_actor, (actor_params, actor_opt_state, log_alpha, alpha_opt_state),
            (state.actor_params, state.actor_opt_state, state.log_alpha, state.alpha_opt_state))

    new_state = state.replace(
        actor_params=actor_params,
        critic_params=critic_params,
        target_critic_params=common.polyak(state.target_critic_params, critic_params, hp["tau"]),
        actor_opt_state=actor_opt_state,
        critic_opt_state=critic_opt_state,
        log_alpha=log_alpha,
        alpha_opt_state=alpha_opt_state,
        normalizer=stats,
        step=state.step + 1,
    )
    metrics = common.metrics_dict(
        critic_loss=c_loss, actor_loss=a_loss, alpha_loss=al_loss, alpha=alpha, q_mean=jnp.mean(q),
        target_mean=jnp.mean(target), log_prob=jnp.mean(log_prob),
        critic_grad_norm=optax.tree.norm(c_grads), actor_grad_norm=optax.tree.norm(a_grads))
    return new_state, metrics


def update(state: AgentState, batch: Transition, key: jax.Array, cfg: AgentConfig
           ) -> Tuple[AgentState, Dict[str, jax.Array]]:
    """One SAC update (eq. 9-11 + entropy-coefficient step)."""
    return stochastic_update(state, batch, key, cfg, n_quantiles=None, td_target_fn=td_target,
                             critic_loss_fn=critic_loss, actor_loss_fn=actor_loss)
