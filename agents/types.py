"""Agent containers shared by DDPG, SAC and TQC: spec, transition, config, state."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple, Optional, Tuple

import jax
from flax import struct

from agents.normalizer import NormalizerState

ALGOS = ("ddpg", "sac", "tqc")

# Hyperparameters each algorithm reads from its state (``AgentState.hparams``) rather than from
# the static config, so that vmapped seeds can train with different values in one program
# (agents.sweep). They start as the config's values.
HPARAMS = {
    "ddpg": ("actor_lr", "critic_lr", "gamma", "tau", "exploration_noise"),
    "sac": ("actor_lr", "critic_lr", "alpha_lr", "gamma", "tau", "exploration_noise"),
    "tqc": ("actor_lr", "critic_lr", "alpha_lr", "gamma", "tau", "exploration_noise"),
}


class Spec(NamedTuple):
    """Sizes the networks are built for."""

    obs_size: int  # length of the agent input [observation, desired_goal]
    action_size: int  # length of the action, each entry in [-1, 1]


@struct.dataclass
class Transition:
    """A batch of (goal-relabeled) transitions, leading axis (B,)."""

    obs: jax.Array  # (B, obs_size) [observation, desired_goal] at t
    action: jax.Array  # (B, A) action taken at t, in [-1, 1]
    reward: jax.Array  # (B,) reward r_t
    next_obs: jax.Array  # (B, obs_size) [observation, desired_goal] at t+1
    discount: jax.Array  # (B,) 1 - d_t: 0.0 where the MDP ended, 1.0 otherwise (truncation bootstraps)


@struct.dataclass
class AgentState:
    """Everything an agent learns; one class for all three algorithms.

    Fields an algorithm does not use are None (DDPG: log_alpha, alpha_opt_state;
    SAC/TQC: target_actor_params), so the pytree of each algorithm is fixed.
    """

    actor_params: Any  # flax variables of the actor
    critic_params: Any  # flax variables of the critic ensemble (leading critic axis inside)
    target_actor_params: Any  # DDPG target actor (Polyak); None for SAC/TQC
    target_critic_params: Any  # Polyak-averaged copy of critic_params
    actor_opt_state: Any  # optax state of the actor optimizer
    critic_opt_state: Any  # optax state of the critic optimizer
    log_alpha: Optional[jax.Array]  # f32 scalar log entropy coefficient; None for DDPG
    alpha_opt_state: Any  # optax state of the log_alpha optimizer; None for DDPG
    normalizer: NormalizerState  # running observation statistics
    step: jax.Array  # int32 number of update() calls so far
    hparams: Any  # {name: f32 scalar} the traced hyperparameters of HPARAMS[algo] (per-seed sweeps)
    spec: Spec = struct.field(pytree_node=False)  # static sizes the networks were built for


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    algo: str = "ddpg"  # ddpg | sac | tqc
    hidden_sizes: Tuple[int, ...] = (256, 256, 256)  # units per hidden layer, actor and critic (ReLU)
    actor_lr: float = 1e-3  # Adam learning rate of the actor, per update
    critic_lr: float = 1e-3  # Adam learning rate of the critic(s), per update
    alpha_lr: float = 1e-3  # Adam learning rate of log(alpha), the entropy coefficient (SAC/TQC)
    gamma: float = 0.95  # discount factor per environment step, in [0, 1]
    tau: float = 0.05  # Polyak step size: target <- tau * online + (1 - tau) * target, in (0, 1]
    # Gaussian action-noise std sigma added to training actions (eq. 8), action units; None = the
    # algorithm's default: 0.2 for DDPG (Table 1), 0.0 for SAC/TQC (their policy samples its own
    # noise; the report's Table 1 lists N(0, 0.2^2) for SAC as well).
    exploration_noise: Optional[float] = None
    target_entropy: Optional[float] = None  # SAC/TQC target entropy, nats; None -> -action_size
    init_alpha: float = 1.0  # initial entropy coefficient alpha (> 0)
    n_critics: int = 2  # critics in the ensemble (SAC/TQC; DDPG always uses 1)
    n_quantiles: int = 25  # TQC quantiles per critic, M
    top_quantiles_to_drop: int = 2  # TQC target atoms dropped per critic (drops this * n_critics)
    huber_kappa: float = 1.0  # TQC quantile Huber threshold kappa, return units
    normalize_obs: bool = True  # normalise agent inputs with running mean/std
    obs_clip: float = 200.0  # raw inputs clipped to +-obs_clip before statistics and normalisation
    norm_clip: float = 5.0  # normalised inputs clipped to +-norm_clip (std units)
    norm_eps: float = 0.01  # floor on the running std, input units
    max_grad_norm: Optional[float] = None  # global-norm gradient clip per optimizer; None = off
    flat_optimizer: bool = False  # Adam over all parameters as one flat vector (fewer GPU kernels)
    policy_delay: int = 1  # critic updates per actor (and alpha) update
    log_std_min: float = -20.0  # lower clip of the SAC/TQC actor log std (SB3 convention)
    log_std_max: float = 2.0  # upper clip of the SAC/TQC actor log std
    axis_name: Optional[str] = None  # data-parallel mesh axis for gradient averaging (set by agents.parallel)

    def __post_init__(self):
        if isinstance(self.hidden_sizes, list):  # YAML/Hydra lists -> tuple (hashable, frozen)
            object.__setattr__(self, "hidden_sizes", tuple(self.hidden_sizes))
        validate_agent_config(self)


def _fail(field: str, value, allowed: str):
    raise ValueError(f"agent.{field}={value!r} is not allowed; {allowed}")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def validate_agent_config(cfg: AgentConfig) -> None:
    """Raise ValueError naming the field, its value and what is allowed."""
    if cfg.algo not in ALGOS:
        _fail("algo", cfg.algo, f"choose one of {ALGOS}")
    hs = cfg.hidden_sizes
    if not (isinstance(hs, tuple) and len(hs) >= 1 and all(_is_int(h) and h >= 1 for h in hs)):
        _fail("hidden_sizes", list(hs) if isinstance(hs, tuple) else hs,  # as given on the command line
              "it must be a non-empty list of integers >= 1")
    for name in ("actor_lr", "critic_lr", "alpha_lr", "init_alpha", "huber_kappa", "obs_clip",
                 "norm_clip", "norm_eps"):
        v = getattr(cfg, name)
        if not (_is_num(v) and v > 0):
            _fail(name, v, "it must be a finite number > 0")
    if not (_is_num(cfg.gamma) and 0.0 <= cfg.gamma <= 1.0):
        _fail("gamma", cfg.gamma, "it must be a number in [0, 1]")
    if not (_is_num(cfg.tau) and 0.0 < cfg.tau <= 1.0):
        _fail("tau", cfg.tau, "it must be a number in (0, 1]")
    if cfg.exploration_noise is not None and not (_is_num(cfg.exploration_noise) and cfg.exploration_noise >= 0):
        _fail("exploration_noise", cfg.exploration_noise,
              "it must be null (the algorithm's default: DDPG 0.2, SAC/TQC 0) or a finite number >= 0")
    if cfg.target_entropy is not None and not _is_num(cfg.target_entropy):
        _fail("target_entropy", cfg.target_entropy, "it must be null (-> -action_size) or a finite number")
    if not (_is_int(cfg.n_critics) and cfg.n_critics >= 1):
        _fail("n_critics", cfg.n_critics, "it must be an integer >= 1")
    if not (_is_int(cfg.n_quantiles) and cfg.n_quantiles >= 1):
        _fail("n_quantiles", cfg.n_quantiles, "it must be an integer >= 1")
    if not (_is_int(cfg.top_quantiles_to_drop) and 0 <= cfg.top_quantiles_to_drop < cfg.n_quantiles):
        _fail("top_quantiles_to_drop", cfg.top_quantiles_to_drop,
              f"it must be an integer in [0, n_quantiles - 1] = [0, {cfg.n_quantiles - 1}]")
    for name in ("normalize_obs", "flat_optimizer"):
        if not isinstance(getattr(cfg, name), bool):
            _fail(name, getattr(cfg, name), "it must be true or false")
    if cfg.max_grad_norm is not None and not (_is_num(cfg.max_grad_norm) and cfg.max_grad_norm > 0):
        _fail("max_grad_norm", cfg.max_grad_norm, "it must be null (off) or a finite number > 0")
    if not (_is_int(cfg.policy_delay) and cfg.policy_delay >= 1):
        _fail("policy_delay", cfg.policy_delay, "it must be an integer >= 1")
    if cfg.axis_name is not None and not isinstance(cfg.axis_name, str):
        _fail("axis_name", cfg.axis_name, "it must be null or a mesh axis name")
    if not _is_num(cfg.log_std_min):
        _fail("log_std_min", cfg.log_std_min, "it must be a finite number")
    if not (_is_num(cfg.log_std_max) and cfg.log_std_max > cfg.log_std_min):
        _fail("log_std_max", cfg.log_std_max, f"it must be a finite number > log_std_min={cfg.log_std_min}")


DEFAULT_EXPLORATION_NOISE = {"ddpg": 0.2, "sac": 0.0, "tqc": 0.0}


def exploration_noise(cfg: AgentConfig) -> float:
    """The action-noise std a config means: its own, or the algorithm's default."""
    return DEFAULT_EXPLORATION_NOISE[cfg.algo] if cfg.exploration_noise is None else float(cfg.exploration_noise)


def default_hparams(cfg: AgentConfig) -> dict:
    """The traced hyperparameters of cfg.algo at their config values, as f32 scalars."""
    import jax.numpy as jnp

    values = {"exploration_noise": exploration_noise(cfg)}
    return {k: jnp.asarray(values.get(k, getattr(cfg, k)), jnp.float32) for k in HPARAMS[cfg.algo]}


def target_entropy(cfg: AgentConfig, action_size: int) -> float:
    """SAC/TQC target entropy in nats: cfg.target_entropy, or -action_size when None."""
    return float(-action_size) if cfg.target_entropy is None else float(cfg.target_entropy)
