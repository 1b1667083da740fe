"""The actor-critic skeleton DDPG, SAC and TQC share: state, one update, the optimizers and the traced
hyperparameters; each algorithm module gives its networks, TD target and losses as an ``Algorithm``."""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Dict, NamedTuple, Optional, Tuple

import jax
import jax.numpy as jnp
import optax

from agents.algos import normalizer
from agents.algos.networks import CriticEnsemble, GaussianActor, sample_tanh_gaussian
from agents.algos.types import AgentState, PolicyParams, Spec, Transition
from agents.config import ALGOS, AgentConfig, SweepConfig, readers

# every update returns exactly these f32 scalars (unused ones 0): the loop scans and logs any algorithm alike
METRIC_KEYS = (
    "critic_loss",
    "actor_loss",
    "alpha_loss",
    "alpha",
    "q_mean",
    "target_mean",
    "log_prob",
    "critic_grad_norm",
    "actor_grad_norm",
)


HPARAMS = {  # the agent's sweepable settings, read from its state: traced per seed
    a: tuple(f.name for f in dataclasses.fields(SweepConfig) if f.metadata["sweep"].into == "agent" and a in readers(f))
    for a in ALGOS
}


def exploration_noise(c: AgentConfig) -> float:
    """The action-noise std a config means: its own, or the algorithm's default."""
    return {"ddpg": 0.2}.get(c.algo, 0.0) if c.exploration_noise is None else float(c.exploration_noise)


def hparam_values(c: AgentConfig) -> dict:
    """{name: float} of the traced hyperparameters of c.algo at their config values."""
    return {k: exploration_noise(c) if k == "exploration_noise" else float(getattr(c, k)) for k in HPARAMS[c.algo]}


def target_entropy(c: AgentConfig, action_size: int) -> float:
    """SAC/TQC target entropy in nats: c.target_entropy, or -action_size when null."""
    return float(-action_size) if c.target_entropy is None else float(c.target_entropy)


class Algorithm(NamedTuple):
    """What distinguishes one actor-critic algorithm from another: its networks, policies, TD target and losses."""

    networks: Callable  # (cfg, spec, grad_rows=None) -> (actor, critic) flax modules (grad_rows: networks.Dense)
    act: Callable  # (state, obs (..., obs_size), key, deterministic, cfg) -> action (..., A) in [-1, 1]
    policy: Callable  # (PolicyParams, obs (..., obs_size), cfg) -> the deterministic action (..., A)
    next_action: Callable  # (state, actor, next_obs (B, O), key) -> (a' (B, A), log pi(a'|s') (B,) or None)
    target: Callable  # (state, target critic output at (s', a'), its log-prob, reward, discount) -> y (B,) | (B, K)
    pi_action: Callable  # (actor, actor params, obs (B, O), key) -> (a ~ pi(.|s) (B, A), log-prob (B,) or None)
    # (state, actor, actor params, obs, next_obs, actor key, target key) -> (pi_action, next_action) of both batches,
    # in one actor forward where the two share the actor (the fused update); the next action not differentiated
    actions: Callable
    critic_loss: Callable  # (critic values, target) -> scalar
    pi_loss: Callable  # (critic output at (s, a ~ pi), its log-prob, alpha) -> the actor's loss
    critic_values: Callable = lambda out: out  # critic output -> what critic_loss takes (DDPG: its one member)
    entropy: bool = True  # an auto-tuned entropy coefficient alpha (SAC, TQC)
    target_actor: bool = False  # a Polyak-averaged target actor (DDPG)


def td_target(reward, discount, next_value, gamma, next_log_prob=None, alpha=None) -> jax.Array:
    """The TD target every algorithm shares: y = r + gamma (1 - d) (V' - alpha log pi(a'|s')), the entropy term
    only where ``next_log_prob`` is given. next_value (B,) or (B, K) (TQC's atoms); reward, discount (= 1 - d),
    next_log_prob (B,), broadcast over K; alpha scalar."""
    lead = (...,) + (None,) * (next_value.ndim - 1)
    soft = next_value if next_log_prob is None else next_value - alpha * next_log_prob[lead]
    return reward[lead] + gamma * discount[lead] * soft


def deterministic(policy_fn: Callable) -> Callable:
    """A deterministic algorithm's action in ``Algorithm``'s stochastic signature: ``policy_fn`` takes the arguments
    without the trailing key, and there is no log-prob (``next_action``, ``pi_action``)."""
    return lambda *args: (policy_fn(*args[:-1]), None)


def deterministic_actions(pi_action: Callable, next_action: Callable) -> Callable:
    """``Algorithm.actions`` of a deterministic algorithm from its key-free ``pi_action`` and ``next_action``."""

    def actions(state, actor, params, obs, next_obs, actor_key, target_key):
        return (pi_action(actor, params, obs), None), (next_action(state, actor, next_obs), None)

    return actions


def without_entropy(target: Callable, pi_loss: Callable) -> tuple:
    """(``Algorithm.target``, ``Algorithm.pi_loss``) of an algorithm with no entropy term from its ``target(state,
    next_q, reward, discount)`` and ``pi_loss(q)``: the log-probs and alpha the skeleton passes are None."""
    return (
        lambda state, next_q, log_prob, reward, discount: target(state, next_q, reward, discount),
        lambda q, log_prob, alpha: pi_loss(q),
    )


def _adam(learning_rate, max_grad_norm: Optional[float] = None) -> optax.GradientTransformation:
    opt = optax.adam(learning_rate)
    return opt if max_grad_norm is None else optax.chain(optax.clip_by_global_norm(max_grad_norm), opt)


def make_optimizer(lr: float, max_grad_norm: Optional[float] = None) -> optax.GradientTransformation:
    """Adam (after a global-norm clip where max_grad_norm is set) whose learning rate, starting at ``lr``, is traced
    in ``opt_state.hyperparams["learning_rate"]`` (optax.inject_hyperparams): vmapped seeds can differ in it."""
    return optax.inject_hyperparams(_adam, static_args="max_grad_norm")(
        learning_rate=jnp.asarray(lr, jnp.float32), max_grad_norm=max_grad_norm
    )


def apply_gradients(params, opt_state, grads, max_grad_norm: Optional[float] = None, axis_name=None):
    """One optimizer step -> (params, opt_state), at the learning rate ``opt_state`` holds (traced per seed:
    ``make_optimizer``); gradients averaged over mesh axis ``axis_name`` first, if given."""
    if axis_name is not None:
        grads = jax.lax.pmean(grads, axis_name)
    optimizer = make_optimizer(opt_state.hyperparams["learning_rate"], max_grad_norm)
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


def preprocess(
    state: AgentState, batch: Transition, cfg: AgentConfig, axis_name: Optional[str] = None
) -> Tuple[normalizer.NormalizerState, jax.Array, jax.Array]:
    """(stats, obs, next_obs): batch.obs (clipped) merged into the statistics, then both normalised with them."""
    if not cfg.normalize_obs:
        return state.normalizer, batch.obs, batch.next_obs
    seen = batch.obs
    if axis_name is not None:  # every device merges the whole global batch: stats stay identical
        seen = jax.lax.all_gather(seen, axis_name, tiled=True)
    stats = normalizer.update(state.normalizer, jnp.clip(seen, -cfg.obs_clip, cfg.obs_clip))
    return stats, normalize_input(stats, batch.obs, cfg), normalize_input(stats, batch.next_obs, cfg)


def select_tree(pred: jax.Array, new, old):
    return jax.tree.map(lambda n, o: jnp.where(pred, n, o), new, old)


def metrics_dict(**values) -> Dict[str, jax.Array]:
    """METRIC_KEYS as f32 scalars; keys not given are 0."""
    unknown = set(values) - set(METRIC_KEYS)
    if unknown:
        raise KeyError(f"unknown metric keys {sorted(unknown)}")
    return {k: jnp.asarray(values.get(k, 0.0), jnp.float32) for k in METRIC_KEYS}


LR_STATES = {"actor_lr": "actor_opt_state", "critic_lr": "critic_opt_state", "alpha_lr": "alpha_opt_state"}


def set_hparams(state: AgentState, values: Dict[str, jax.Array]) -> AgentState:
    """The state with traced hyperparameters replaced (broadcast over seed/device axes), learning rates in the
    optimizer states, the others in ``state.hparams``."""
    hparams = dict(state.hparams)
    opts = {}
    for name, v in values.items():
        if name in LR_STATES:
            opt = opts.get(LR_STATES[name], getattr(state, LR_STATES[name]))
            lr = opt.hyperparams["learning_rate"]
            opts[LR_STATES[name]] = opt._replace(
                hyperparams={**opt.hyperparams, "learning_rate": jnp.broadcast_to(jnp.asarray(v, lr.dtype), lr.shape)}
            )
        else:
            hparams[name] = jnp.broadcast_to(jnp.asarray(v, jnp.float32), hparams[name].shape)
    return state.replace(hparams=hparams, **opts)


def get_hparams(state: AgentState) -> Dict[str, jax.Array]:
    """Every traced hyperparameter of the state by name (learning rates read from the optimizers)."""
    lrs = {
        name: getattr(state, attr).hyperparams["learning_rate"]
        for name, attr in LR_STATES.items()
        if getattr(state, attr) is not None
    }
    return {**lrs, **state.hparams}


def init_state(alg: Algorithm, key: jax.Array, spec: Spec, cfg: AgentConfig) -> AgentState:
    """Random networks, target copies, optimizer states, log(init_alpha), empty normalizer, config hparams."""
    actor_key, critic_key = jax.random.split(key)
    actor, critic = alg.networks(cfg, spec)
    obs = jnp.zeros((1, spec.obs_size), jnp.float32)
    action = jnp.zeros((1, spec.action_size), jnp.float32)
    actor_params = actor.init(actor_key, obs)
    critic_params = critic.init(critic_key, obs, action)
    log_alpha = jnp.asarray(math.log(cfg.init_alpha), jnp.float32) if alg.entropy else None
    values = hparam_values(cfg)
    return AgentState(
        actor_params=actor_params,
        critic_params=critic_params,
        target_actor_params=copy_tree(actor_params) if alg.target_actor else None,
        target_critic_params=copy_tree(critic_params),
        actor_opt_state=make_optimizer(cfg.actor_lr, cfg.max_grad_norm).init(actor_params),
        critic_opt_state=make_optimizer(cfg.critic_lr, cfg.max_grad_norm).init(critic_params),
        log_alpha=log_alpha,
        alpha_opt_state=make_optimizer(cfg.alpha_lr).init(log_alpha) if alg.entropy else None,
        normalizer=normalizer.init(spec.obs_size),
        step=jnp.zeros((), jnp.int32),
        hparams={k: jnp.asarray(v, jnp.float32) for k, v in values.items() if k not in LR_STATES},
        spec=spec,
    )


def gaussian_networks(cfg: AgentConfig, spec, n_quantiles: Optional[int] = None, grad_rows: Optional[int] = None):
    """SAC's and TQC's (actor, critic): tanh-Gaussian actor; n_critics-member ensemble, (N, B) or (N, B, M)."""
    actor = GaussianActor(cfg.hidden_sizes, spec.action_size, cfg.log_std_min, cfg.log_std_max, grad_rows)
    return actor, CriticEnsemble(cfg.hidden_sizes, cfg.n_critics, n_quantiles, grad_rows)


def policy_params(state: AgentState) -> PolicyParams:
    """The part of ``state`` the deterministic policy reads."""
    return PolicyParams(state.actor_params, state.normalizer, state.spec)


def gaussian_policy(params: PolicyParams, obs: jax.Array, cfg: AgentConfig) -> jax.Array:
    """SAC's and TQC's deterministic policy: tanh of the pre-tanh Gaussian's mean. (..., A)."""
    actor, _ = gaussian_networks(cfg, params.spec)
    mean, _ = actor.apply(params.actor_params, normalize_input(params.normalizer, obs, cfg))
    return jnp.tanh(mean)


def gaussian_act(state: AgentState, obs: jax.Array, key: jax.Array, deterministic, cfg: AgentConfig) -> jax.Array:
    """SAC's and TQC's policy (..., A): tanh(mean) when deterministic, else clip(tanh(mean + std * eps) +
    N(0, exploration_noise^2), -1, 1)."""
    actor, _ = gaussian_networks(cfg, state.spec)
    mean, log_std = actor.apply(state.actor_params, normalize_input(state.normalizer, obs, cfg))
    sample, _ = sample_tanh_gaussian(key, mean, log_std)
    noise = state.hparams["exploration_noise"] * jax.random.normal(jax.random.fold_in(key, 1), mean.shape, mean.dtype)
    return jnp.where(deterministic, jnp.tanh(mean), jnp.clip(sample + noise, -1.0, 1.0))


def gaussian_pi_action(actor, params, obs: jax.Array, key: jax.Array):
    """a ~ pi(.|s), reparameterised, and its log-prob: ((B, A), (B,))."""
    return sample_tanh_gaussian(key, *actor.apply(params, obs))


def gaussian_next_action(state: AgentState, actor, next_obs: jax.Array, key: jax.Array):
    """The TD target's a' ~ pi(.|s') from the current actor, and its log-prob."""
    return gaussian_pi_action(actor, state.actor_params, next_obs, key)


def gaussian_actions(state: AgentState, actor, params, obs, next_obs, actor_key, target_key):
    """pi's actions at s and s' from one actor forward over both batches (2B rows); the next ones not
    differentiated. ((a, log-prob), (a', log-prob'))."""
    b = obs.shape[0]
    mean, log_std = actor.apply(params, jnp.concatenate([obs, next_obs]))
    next_mean, next_log_std = jax.lax.stop_gradient((mean[b:], log_std[b:]))
    return sample_tanh_gaussian(actor_key, mean[:b], log_std[:b]), sample_tanh_gaussian(
        target_key, next_mean, next_log_std
    )


def alpha_loss(log_alpha: jax.Array, log_prob: jax.Array, target_entropy: float) -> jax.Array:
    """-mean_B log_alpha * (log pi(a|s) + target_entropy), log-prob not differentiated."""
    return -jnp.mean(log_alpha * jax.lax.stop_gradient(log_prob + target_entropy))
