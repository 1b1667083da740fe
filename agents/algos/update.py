"""One gradient step of an ``Algorithm`` (agents.algos.common), in either order ``agent.update`` names:
``sequential`` (SB3's: the actor learns against the critic this step updated) or ``fused`` (Brax's SAC order: every
loss of the step's starting parameters, in one backward pass with the actor's and critics' forwards batched)."""

from __future__ import annotations

from typing import Dict, Optional, Tuple

import jax
import jax.numpy as jnp
import optax

from agents.algos.common import (
    Algorithm,
    alpha_loss,
    apply_gradients,
    metrics_dict,
    polyak,
    preprocess,
    select_tree,
    target_entropy,
)
from agents.algos.types import AgentState, Transition
from agents.config import AgentConfig


def update(
    alg: Algorithm,
    state: AgentState,
    batch: Transition,
    key: jax.Array,
    cfg: AgentConfig,
    axis_name: Optional[str] = None,
) -> Tuple[AgentState, Dict[str, jax.Array]]:
    """One gradient step of ``cfg.update``'s order (``sequential_update``, ``fused_update``)."""
    step = fused_update if cfg.update == "fused" else sequential_update
    return step(alg, state, batch, key, cfg, axis_name)


def sequential_update(
    alg: Algorithm,
    state: AgentState,
    batch: Transition,
    key: jax.Array,
    cfg: AgentConfig,
    axis_name: Optional[str] = None,
) -> Tuple[AgentState, Dict[str, jax.Array]]:
    """Normaliser merge, critic step, actor and alpha steps (every policy_delay updates) against the updated
    critic, Polyak averaging of the targets (the order of SB3's SAC, TQC and DDPG, the report's)."""
    target_key, actor_key = jax.random.split(key)
    actor, critic = alg.networks(cfg, state.spec)
    stats, obs, next_obs = preprocess(state, batch, cfg, axis_name)
    alpha = jnp.exp(state.log_alpha) if alg.entropy else None

    next_action, next_log_prob = alg.next_action(state, actor, next_obs, target_key)
    next_out = critic.apply(state.target_critic_params, next_obs, next_action)
    target = alg.target(state, next_out, next_log_prob, batch.reward, batch.discount)

    def c_loss_fn(params):
        q = alg.critic_values(critic.apply(params, obs, batch.action))  # (B,), (N, B) or (N, B, M)
        return alg.critic_loss(q, target), q

    (c_loss, q), c_grads = jax.value_and_grad(c_loss_fn, has_aux=True)(state.critic_params)
    critic_params, critic_opt_state = apply_gradients(
        state.critic_params, state.critic_opt_state, c_grads, cfg.max_grad_norm, axis_name
    )

    def a_loss_fn(params):
        action, log_prob = alg.pi_action(actor, params, obs, actor_key)
        return alg.pi_loss(critic.apply(critic_params, obs, action), log_prob, alpha), log_prob

    (a_loss, log_prob), a_grads = jax.value_and_grad(a_loss_fn, has_aux=True)(state.actor_params)
    actor_params, actor_opt_state = apply_gradients(
        state.actor_params, state.actor_opt_state, a_grads, cfg.max_grad_norm, axis_name
    )
    al = alpha_step(alg, state, log_prob, cfg, axis_name)
    return finish(
        alg,
        state,
        cfg,
        stats,
        (critic_params, critic_opt_state),
        (actor_params, actor_opt_state),
        al,
        dict(
            critic_loss=c_loss,
            actor_loss=a_loss,
            q_mean=jnp.mean(q),
            target_mean=jnp.mean(target),
            critic_grad_norm=optax.tree.norm(c_grads),
            actor_grad_norm=optax.tree.norm(a_grads),
        ),
        alpha,
        log_prob,
    )


def fused_update(
    alg: Algorithm,
    state: AgentState,
    batch: Transition,
    key: jax.Array,
    cfg: AgentConfig,
    axis_name: Optional[str] = None,
) -> Tuple[AgentState, Dict[str, jax.Array]]:
    """The critic, actor and alpha losses of the step's starting parameters (the actor against the critic before
    this step's update: Brax's SAC order) in one backward pass: one actor forward over [s; s'] where the target's
    action comes from the actor, one forward of the critics over [(s, a); (s, pi(s))] whose parameters learn from
    the first half only (``networks.Dense``'s grad_rows), then the three optimizer steps and Polyak averaging."""
    target_key, actor_key = jax.random.split(key)
    b = batch.reward.shape[0]
    actor, critic = alg.networks(cfg, state.spec)
    actor_rows, critic_rows = alg.networks(cfg, state.spec, grad_rows=b)
    stats, obs, next_obs = preprocess(state, batch, cfg, axis_name)
    alpha = jnp.exp(state.log_alpha) if alg.entropy else None
    ent_target = target_entropy(cfg, state.spec.action_size)

    def losses(params):
        (action, log_prob), (next_action, next_log_prob) = alg.actions(
            state, actor_rows, params["actor"], obs, next_obs, actor_key, target_key
        )
        next_out = critic.apply(state.target_critic_params, next_obs, next_action)
        target = jax.lax.stop_gradient(alg.target(state, next_out, next_log_prob, batch.reward, batch.discount))
        both = critic_rows.apply(
            params["critic"], jnp.concatenate([obs, obs]), jnp.concatenate([batch.action, action])
        )  # (N, 2B) or (N, 2B, M)
        q = alg.critic_values(both[:, :b])
        c_loss = alg.critic_loss(q, target)
        a_loss = alg.pi_loss(both[:, b:], log_prob, alpha)
        al_loss = alpha_loss(params["log_alpha"], log_prob, ent_target) if alg.entropy else 0.0
        return c_loss + a_loss + al_loss, (c_loss, a_loss, al_loss, q, target, log_prob)

    params = {"critic": state.critic_params, "actor": state.actor_params}
    if alg.entropy:
        params["log_alpha"] = state.log_alpha
    grads, (c_loss, a_loss, al_loss, q, target, log_prob) = jax.grad(losses, has_aux=True)(params)
    critic = apply_gradients(state.critic_params, state.critic_opt_state, grads["critic"], cfg.max_grad_norm, axis_name)
    actor = apply_gradients(state.actor_params, state.actor_opt_state, grads["actor"], cfg.max_grad_norm, axis_name)
    al = None
    if alg.entropy:
        log_alpha, alpha_opt_state = apply_gradients(
            state.log_alpha, state.alpha_opt_state, grads["log_alpha"], axis_name=axis_name
        )
        al = (log_alpha, alpha_opt_state, al_loss)
    return finish(
        alg,
        state,
        cfg,
        stats,
        critic,
        actor,
        al,
        dict(
            critic_loss=c_loss,
            actor_loss=a_loss,
            q_mean=jnp.mean(q),
            target_mean=jnp.mean(target),
            critic_grad_norm=optax.tree.norm(grads["critic"]),
            actor_grad_norm=optax.tree.norm(grads["actor"]),
        ),
        alpha,
        log_prob,
    )


def alpha_step(alg: Algorithm, state: AgentState, log_prob, cfg: AgentConfig, axis_name):
    """(log_alpha, its optimizer state, alpha loss) after the alpha step with the actor step's log-probs; None
    without an entropy coefficient."""
    if not alg.entropy:
        return None
    ent_target = target_entropy(cfg, state.spec.action_size)
    al_loss, al_grad = jax.value_and_grad(alpha_loss)(state.log_alpha, log_prob, ent_target)
    log_alpha, alpha_opt_state = apply_gradients(state.log_alpha, state.alpha_opt_state, al_grad, axis_name=axis_name)
    return log_alpha, alpha_opt_state, al_loss


def finish(alg, state, cfg, stats, critic, actor, al, metrics, alpha, log_prob):
    """The state after a step's optimizer updates (the actor's and alpha's every policy_delay steps) and Polyak
    averaging of the targets, and the step's metrics."""
    critic_params, critic_opt_state = critic
    new = {"actor_params": actor[0], "actor_opt_state": actor[1]}
    old = {"actor_params": state.actor_params, "actor_opt_state": state.actor_opt_state}
    extra = {}
    if al is not None:
        new["log_alpha"], new["alpha_opt_state"], al_loss = al
        old["log_alpha"], old["alpha_opt_state"] = state.log_alpha, state.alpha_opt_state
        extra = {"alpha_loss": al_loss, "alpha": alpha, "log_prob": jnp.mean(log_prob)}
    if cfg.policy_delay > 1:
        new = select_tree(state.step % cfg.policy_delay == 0, new, old)
    hp = state.hparams
    if alg.target_actor:
        new["target_actor_params"] = polyak(state.target_actor_params, new["actor_params"], hp["tau"])
    new_state = state.replace(
        **new,
        critic_params=critic_params,
        target_critic_params=polyak(state.target_critic_params, critic_params, hp["tau"]),
        critic_opt_state=critic_opt_state,
        normalizer=stats,
        step=state.step + 1,
    )
    return new_state, metrics_dict(**metrics, **extra)
