"""Pieces shared by the three agents: optimizers, Polyak averaging, input normalisation."""

from __future__ import annotations

from typing import Dict, Tuple

import jax
import jax.numpy as jnp
import optax

from agents import normalizer
from agents.types import AgentConfig, AgentState, Transition

# Every agent's update returns exactly these f32 scalars (unused ones are 0), so the loop can
# scan and log any algorithm the same way.
METRIC_KEYS = ("critic_loss", "actor_loss", "alpha_loss", "alpha", "q_mean", "target_mean",
               "log_prob", "critic_grad_norm", "actor_grad_norm")


def make_optimizer(lr, cfg: AgentConfig) -> optax.GradientTransformation:
    """Adam(lr), preceded by a global-norm clip when cfg.max_grad_norm is not None.

    cfg.flat_optimizer: run the optimizer on all parameters concatenated into one vector
    (optax.flatten), so that its element-wise maths is a few large kernels instead of a few per
    parameter array; the same numbers up to float rounding, a different opt_state layout.
    """
    opt = optax.adam(lr)
    if cfg.max_grad_norm is not None:
        opt = optax.chain(optax.clip_by_global_norm(cfg.max_grad_norm), opt)
    return optax.flatten(opt) if cfg.flat_optimizer else opt


def apply_gradients(optimizer: optax.GradientTransformation, params, opt_state, grads, axis_name=None):
    """One optimizer step: returns (params, opt_state).

    axis_name: under data parallelism (agents.parallel), gradients are averaged over that mesh
    axis first, so every device applies the same step and parameters stay identical.
    """
    if axis_name is not None:
        grads = jax.lax.pmean(grads, axis_name)
    updates, opt_state = optimizer.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state


def polyak(target, online, tau: float):
    """target <- tau * online + (1 - tau) * target (optax.incremental_update)."""
    return optax.incremental_update(online, target, step_size=tau)


def copy_tree(tree):
    """Fresh buffers (a target network must not alias its online network under donation)."""
    return jax.tree.map(jnp.copy, tree)


def normalize_input(stats: normalizer.NormalizerState, obs: jax.Array, cfg: AgentConfig) -> jax.Array:
    """Agent input as the networks see it (identity when normalize_obs is off)."""
    if not cfg.normalize_obs:
        return obs
    return normalizer.normalize(stats, obs, cfg.norm_clip, eps=cfg.norm_eps, obs_clip=cfg.obs_clip)


def preprocess(state: AgentState, batch: Transition, cfg: AgentConfig
               ) -> Tuple[normalizer.NormalizerState, jax.Array, jax.Array]:
    """Merge batch.obs (clipped to +-obs_clip) into the statistics first, then normalise
    obs and next_obs with the updated statistics. Returns (stats, obs, next_obs)."""
    if not cfg.normalize_obs:
        return state.normalizer, batch.obs, batch.next_obs
    seen = batch.obs
    if cfg.axis_name is not None:  # every device merges the whole global batch: stats stay identical
        seen = jax.lax.all_gather(seen, cfg.axis_name, tiled=True)
    stats = normalizer.update(state.normalizer, jnp.clip(seen, -cfg.obs_clip, cfg.obs_clip))
    return stats, normalize_input(stats, batch.obs, cfg), normalize_input(stats, batch.next_obs, cfg)


def select_tree(pred: jax.Array, new, old):
    """Elementwise where(pred, new, old) over two pytrees of the same structure."""
    return jax.tree.map(lambda n, o: jnp.where(pred, n, o), new, old)


def metrics_dict(**values) -> Dict[str, jax.Array]:
    """METRIC_KEYS as f32 scalars; keys not given are 0."""
    unknown = set(values) - set(METRIC_KEYS)
    if unknown:
        raise KeyError(f"unknown metric keys {sorted(unknown)}")
    return {k: jnp.asarray(values.get(k, 0.0), jnp.float32) for k in METRIC_KEYS}
