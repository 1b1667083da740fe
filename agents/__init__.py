"""Pure-functional off-policy agents (DDPG, SAC, TQC) behind one interface.

    agent = make_agent(cfg)
    state = agent.init(key, spec)
    action = agent.act(state, obs, key, deterministic)
    state, metrics = agent.update(state, batch, key)
"""

from __future__ import annotations

from typing import Callable, NamedTuple

from agents import ddpg, sac, tqc
from agents.types import ALGOS, AgentConfig, AgentState, Spec, Transition, target_entropy

__all__ = ["Agent", "AgentConfig", "AgentState", "Spec", "Transition", "make_agent", "target_entropy"]

_MODULES = {"ddpg": ddpg, "sac": sac, "tqc": tqc}


class Agent(NamedTuple):
    init: Callable  # (key, spec) -> AgentState
    act: Callable  # (state, obs (..., obs_size), key, deterministic) -> action (..., A) in [-1, 1]
    update: Callable  # (state, batch: Transition (B,), key) -> (state, metrics: dict of f32 scalars)


def make_agent(cfg: AgentConfig) -> Agent:
    """The three pure functions of cfg.algo, closed over cfg."""
    if cfg.algo not in _MODULES:
        raise ValueError(f"agent.algo={cfg.algo!r} is not allowed; choose one of {ALGOS}")
    mod = _MODULES[cfg.algo]

    def init(key, spec):
        return mod.init(key, Spec(int(spec.obs_size), int(spec.action_size)), cfg)

    def act(state, obs, key, deterministic):
        return mod.act(state, obs, key, deterministic, cfg)

    def update(state, batch, key):
        return mod.update(state, batch, key, cfg)

    return Agent(init=init, act=act, update=update)
