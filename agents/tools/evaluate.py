"""Evaluate a run's latest checkpoint: deterministic episodes, success rate and final distance.

    python -m agents.evaluate runs/<run dir> --episodes 100
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os

from mjx_push import xla_flags


def evaluate_run(run_dir: str, episodes: int, seed: int = 0) -> dict:
    """Evaluate every seed of a run's latest checkpoint on ``episodes`` episodes (PRNG seed ``seed``),
    on this machine's first device; writes and returns eval.json's contents."""
    import jax
    import numpy as np

    from agents.host.policy import load_agent
    from agents.host.program import build_program

    cfg, agent_state, env_steps = load_agent(run_dir)
    one = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, eval_episodes=episodes, num_devices=1))
    keys = jax.random.split(jax.random.PRNGKey(seed), cfg.train.num_seeds)
    m = jax.device_get(build_program(one).evaluate(agent_state, keys))
    out = {
        "run_dir": run_dir,
        "episodes_per_seed": episodes,
        "env_steps": int(np.asarray(env_steps)[0]),
        "success": np.asarray(m["eval_success"]).tolist(),
        "success_mean": float(np.mean(m["eval_success"])),
        "final_distance": np.asarray(m["eval_final_distance"]).tolist(),
        "final_distance_mean": float(np.mean(m["eval_final_distance"])),
    }
    with open(os.path.join(run_dir, "eval.json"), "w") as f:
        json.dump(out, f, indent=2)
    return out


def main(argv=None):
    xla_flags.configure()
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0, help="PRNG seed of the evaluation episodes")
    a = p.parse_args(argv)
    if a.episodes < 1:
        p.error(f"--episodes={a.episodes} is not allowed; it must be >= 1")
    out = evaluate_run(a.run_dir, a.episodes, a.seed)
    print(
        f"{a.run_dir}: success {out['success_mean']:.3f} per seed {['%.3f' % s for s in out['success']]}, "
        f"mean final distance {out['final_distance_mean']:.4f} m over {a.episodes} episodes per seed "
        f"(at {out['env_steps']:,} env steps); saved eval.json"
    )

