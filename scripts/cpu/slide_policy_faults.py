"""A FrankaSlide policy's deterministic episodes split by how they end: at the goal, at a physics fault (the env's
``nonfinite``: on MuJoCo C a state MuJoCo reset for a bad acceleration, which ends the episode), or at the time
limit, with the final puck-goal distances of the last and how far their pucks moved (docs/RESULTS.md, "FrankaSlide at
CPU scale on MuJoCo C"):

    python scripts/cpu/slide_policy_faults.py policies/sac_slide_cpu/policy.msgpack --episodes 200

The same episodes as ``mjx-push evaluate --policy <file> --episodes N --seed S`` (the same reset keys). Prints one
JSON line.
"""

from __future__ import annotations

import argparse
import json

import jax
import numpy as np

from agents.host.policy import resolve_policy
from agents.training.loop import policy_input
from mjx_push.rollout import rollout


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("policy", help="an exported policy file (mjx-push export: .msgpack or .onnx)")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0, help="PRNG seed of the episodes")
    a = p.parse_args(argv)
    env_cfg, env, loaded = resolve_policy(a.policy, None)
    if env_cfg.task != "slide":
        raise SystemExit(f"error: {a.policy} is a policy for env.task={env_cfg.task!r}; this script measures slide")

    def record(state, action, nxt, live):
        return live & nxt.info["nonfinite"], state.obs["achieved_goal"]

    def run(key):
        ep = rollout(env, lambda obs, _: loaded.policy(policy_input(obs)), a.episodes, key, record)
        end = ep.state.obs["achieved_goal"]
        faults, puck = ep.records
        dist = jax.numpy.linalg.norm(end - ep.state.obs["desired_goal"], axis=-1)
        moved = jax.numpy.linalg.norm(end - puck[0], axis=-1)  # from the reset's puck
        return ep.success, faults.any(axis=0), dist, moved

    out = jax.device_get(jax.jit(run)(jax.random.PRNGKey(a.seed)))
    success, fault, dist, moved = (np.asarray(x) for x in out)
    missed = ~success & ~fault

    def pct(x, where):
        return [round(float(q), 4) for q in np.percentile(x[where], [10, 50, 90])] if where.any() else None

    n = a.episodes
    print(
        json.dumps(
            {
                "policy": a.policy,
                "backend": env.backend,
                "episodes": n,
                "seed": a.seed,
                "success": float(success.mean()),
                "fault": float(fault.mean()),
                "fault_and_success": float((fault & success).mean()),
                "time_limit": float(missed.mean()),
                "success_without_fault": float(success[~fault].mean()) if (~fault).any() else None,
                "time_limit_final_distance_m_p10_p50_p90": pct(dist, missed),
                "time_limit_puck_moved_m_p10_p50_p90": pct(moved, missed),
                "time_limit_puck_moved_under_5cm": float((moved[missed] < 0.05).mean()) if missed.any() else None,
            }
        )
    )


if __name__ == "__main__":
    main()
