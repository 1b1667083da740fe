"""Per-seed hyperparameter sweeps inside one compiled program.

The vmapped seeds of a run can train with different values of the hyperparameters that the
loop and the agents read from their state rather than from the static config:

    python train.py algo=sac train.num_seeds=10 'sweep.n_sampled_goal=[4,4,4,4,4,0,0,0,0,0]'
    python train.py algo=sac train.num_seeds=4 'sweep.critic_lr=[3e-4,1e-3,3e-4,1e-3]' 'sweep.tau=[0.05,0.05,0.01,0.01]'

Each ``sweep.<name>`` is a list with one value per seed (``train.num_seeds`` long). Allowed names:
``n_sampled_goal`` (HER relabels per real transition, an integer >= 0; 0 = no relabeling, i.e. no
HER for that seed) and the algorithm's ``agents.types.HPARAMS`` (learning rates, gamma, tau,
the Gaussian action noise added to training actions). Everything that changes a shape (network sizes, batch size, number of
envs) is not traceable: sweep those with Hydra multirun (``python train.py -m ...``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, List, Mapping, Sequence, Tuple

import jax.numpy as jnp

from agents.her import relabel_prob_for
from agents.types import HPARAMS, AgentConfig

LOOP_KEYS = ("n_sampled_goal",)

Sweep = Tuple[Tuple[str, Tuple[float, ...]], ...]  # frozen: ((name, per-seed values), ...)


def allowed_keys(algo: str) -> Tuple[str, ...]:
    return LOOP_KEYS + HPARAMS.get(algo, ())


def _fail(key: str, value, allowed: str):
    raise ValueError(f"{key}={value!r} is not allowed; {allowed}")


def build_sweep(values: Mapping[str, Any] | None, agent: AgentConfig, num_seeds: int, her_strategy: str) -> Sweep:
    """Validate the ``sweep`` mapping of a run config and freeze it (sorted by name)."""
    if values is None:
        return ()
    if not isinstance(values, Mapping):
        _fail("sweep", values, "it must be a mapping of sweep.<name> to a list with one value per seed")
    allowed = allowed_keys(agent.algo)
    out = []
    for name in sorted(values):
        key, vals = f"sweep.{name}", values[name]
        if vals is None:  # not swept (configs/config.yaml lists every name as null)
            continue
        if name not in allowed:
            _fail(key, vals, f"the sweepable names for agent.algo={agent.algo!r} are {list(allowed)} "
                             "(shape-changing settings: use Hydra multirun, python train.py -m ...)")
        if isinstance(vals, (str, bytes)) or not isinstance(vals, Sequence):
            _fail(key, vals, f"it must be a list with one value per seed (train.num_seeds={num_seeds})")
        vals = list(vals)
        if len(vals) != num_seeds:
            _fail(key, vals, f"it must have one value per seed: {num_seeds} values (train.num_seeds), not {len(vals)}")
        for i, v in enumerate(vals):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                _fail(f"{key}[{i}]", v, "it must be a finite number")
            if name == "n_sampled_goal":
                if not (isinstance(v, int) or float(v).is_integer()) or v < 0:
                    _fail(f"{key}[{i}]", v, "it must be an integer >= 0 (0 = no relabeling)")
            else:
                try:  # the agent's own range checks, per value
                    dataclasses.replace(agent, **{name: v})
                except ValueError as e:
                    _fail(f"{key}[{i}]", v, str(e).split("is not allowed; ", 1)[-1])
        if name == "n_sampled_goal" and her_strategy == "none":
            _fail(key, vals, "train.her_strategy is 'none', so no seed relabels: set train.her_strategy=future")
        out.append((name, tuple(float(v) for v in vals)))
    return tuple(out)


def as_dict(sweep: Sweep) -> Dict[str, List[float]]:
    return {k: list(v) for k, v in sweep}


def apply(ts, sweep: Sweep):
    """Set the swept values in a vmapped TrainState (leading seed axis; any device axis before it)."""
    if not sweep:
        return ts
    hparams = dict(ts.agent.hparams)
    relabel = ts.relabel_prob
    for name, vals in sweep:
        if name == "n_sampled_goal":
            v = jnp.asarray([relabel_prob_for(int(k)) for k in vals], jnp.float32)
            relabel = jnp.broadcast_to(v, relabel.shape)
        else:
            hparams[name] = jnp.broadcast_to(jnp.asarray(vals, jnp.float32), hparams[name].shape)
    return ts.replace(agent=ts.agent.replace(hparams=hparams), relabel_prob=relabel)


def groups(sweep: Sweep, num_seeds: int) -> List[Tuple[str, List[int]]]:
    """Seeds with the same swept values: [(label like 'n_sampled_goal=0', [seed indices])], in order."""
    if not sweep:
        return [("all", list(range(num_seeds)))]
    out: Dict[str, List[int]] = {}
    for s in range(num_seeds):
        label = ",".join(f"{name}={vals[s]:g}" for name, vals in sweep)
        out.setdefault(label, []).append(s)
    return list(out.items())
