"""Agent containers shared by DDPG, SAC and TQC: spec, transition, state."""

from __future__ import annotations

from typing import Any, NamedTuple, Optional

import jax
from flax import struct

from agents.algos.normalizer import NormalizerState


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
    """Everything an agent learns, one class for all three algorithms; fields an algorithm does not use are None."""

    actor_params: Any
    critic_params: Any  # flax variables of the critic ensemble (leading critic axis inside)
    target_actor_params: Any  # DDPG target actor (Polyak); None for SAC/TQC
    target_critic_params: Any  # Polyak-averaged copy of critic_params
    actor_opt_state: Any
    critic_opt_state: Any
    log_alpha: Optional[jax.Array]  # f32 scalar log entropy coefficient; None for DDPG
    alpha_opt_state: Any  # optax state of the log_alpha optimizer; None for DDPG
    normalizer: NormalizerState
    step: jax.Array  # int32 number of update() calls so far
    hparams: Any  # {name: f32 scalar} traced gamma, tau, exploration_noise (learning rates: in the opt states)
    spec: Spec = struct.field(pytree_node=False)


@struct.dataclass
class PolicyParams:
    """What an agent's deterministic policy reads (``Agent.policy``): the actor and the input statistics, a
    frozen copy of which the loop's evaluation runs while training goes on."""

    actor_params: Any
    normalizer: NormalizerState
    spec: Spec = struct.field(pytree_node=False)
