"""Pure-functional off-policy agents (DDPG, SAC, TQC) behind one interface: ``make_agent(cfg)`` -> ``Agent``
(``init(key, spec)``, ``act(state, obs, key, deterministic)``, ``update(state, batch, key)``, and the deterministic
``policy(policy_params(state), obs)``)."""

from __future__ import annotations

from typing import Callable, NamedTuple, Optional

from agents.algos import common, ddpg, sac, tqc
from agents.algos.types import AgentState, PolicyParams, Spec, Transition
from agents.algos.update import update as update_step
from agents.config import ALGOS, AgentConfig

__all__ = ["Agent", "AgentState", "PolicyParams", "Spec", "Transition", "make_agent"]

_MODULES = {"ddpg": ddpg, "sac": sac, "tqc": tqc}


class Agent(NamedTuple):
    init: Callable  # (key, spec) -> AgentState
    act: Callable  # (state, obs (..., obs_size), key, deterministic) -> action (..., A) in [-1, 1]
    update: Callable  # (state, batch: Transition (B,), key) -> (state, metrics: dict of f32 scalars)
    policy_params: Callable  # state -> PolicyParams: what the deterministic policy reads
    policy: Callable  # (PolicyParams, obs (..., obs_size)) -> the deterministic action (..., A), no PRNG op
    q_values: Callable  # (state, obs (B, obs_size), action (B, A)) -> the critics' output (N, B) or (N, B, M)


def make_agent(cfg: AgentConfig, axis_name: Optional[str] = None) -> Agent:
    """The pure functions of cfg.algo; axis_name: the data-parallel mesh axis of the update (None: one device)."""
    if cfg.algo not in _MODULES:
        raise ValueError(f"agent.algo={cfg.algo!r} is not allowed; choose one of {ALGOS}")
    alg = _MODULES[cfg.algo].algorithm(cfg)

    def init(key, spec):
        return common.init_state(alg, key, Spec(int(spec.obs_size), int(spec.action_size)), cfg)

    def act(state, obs, key, deterministic):
        return alg.act(state, obs, key, deterministic, cfg)

    def update(state, batch, key):
        return update_step(alg, state, batch, key, cfg, axis_name)

    def policy(params, obs):
        return alg.policy(params, obs, cfg)

    def q_values(state, obs, action):
        return alg.networks(cfg, state.spec)[1].apply(state.critic_params, obs, action)

    return Agent(
        init=init, act=act, update=update, policy_params=common.policy_params, policy=policy, q_values=q_values
    )
