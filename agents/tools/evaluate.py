"""Evaluate a run's latest checkpoint, or an exported policy file (msgpack or ONNX): deterministic
episodes, success rate and final distance.

    mjx-push evaluate runs/<run dir> --episodes 100
    mjx-push evaluate --policy policy_s0.onnx --episodes 100     # the env config stored in the file
    mjx-push evaluate runs/<run dir> --policy policy_s0.onnx     # the run's env config (same task)"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os

from mjx_push.config import BACKENDS


def evaluate_run(run_dir: str, episodes: int, seed: int = 0) -> dict:
    """Evaluate every seed of a run's latest checkpoint on ``episodes`` episodes; write and return eval.json's."""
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


def evaluate_policy(env, policy, episodes: int, seed: int = 0) -> dict:
    """Success rate (the goal reached before the episode ends) and mean final distance (m) of ``episodes``
    deterministic episodes of ``policy(obs (N, obs_size)) -> action (N, A)`` on ``env``, in one jitted rollout."""
    import jax

    from agents.training.loop import policy_input
    from mjx_push.rollout import rollout, success_and_distance

    def run(key):
        return success_and_distance(rollout(env, lambda obs, _: policy(policy_input(obs)), episodes, key))

    success, dist = jax.device_get(jax.jit(run)(jax.random.PRNGKey(seed)))
    return {"episodes": episodes, "success": float(success), "final_distance": float(dist)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", nargs="?", default=None, help="run directory (its latest checkpoint)")
    p.add_argument(
        "--policy",
        default=None,
        help="an exported policy file (mjx-push export: .msgpack or .onnx) "
        "instead of the checkpoint; with run_dir, evaluated on the run's env",
    )
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0, help="PRNG seed of the evaluation episodes")
    p.add_argument(
        "--env.backend",
        dest="backend",
        choices=BACKENDS,
        default=None,
        help="physics engine to evaluate a --policy on (default: the one its env config names)",
    )
    a = p.parse_args(argv)
    if a.run_dir is None and a.policy is None:
        p.error("give a run directory or --policy FILE")
    if a.episodes < 1:
        p.error(f"--episodes={a.episodes} is not allowed; it must be >= 1")
    if a.policy is not None:
        from agents.host.policy import resolve_policy
        from agents.host.report import engine_name

        env_cfg, env, loaded = resolve_policy(a.policy, a.run_dir, a.backend)
        out = evaluate_policy(env, loaded.policy, a.episodes, a.seed)
        engine = engine_name(env_cfg)
        engine = f", {engine}" if engine else ""
        print(
            f"{a.policy} ({loaded.kind}, env.task={env_cfg.task!r}{engine}): success {out['success']:.3f}, mean final "
            f"distance {out['final_distance']:.4f} m over {a.episodes} episodes"
        )
        return
    out = evaluate_run(a.run_dir, a.episodes, a.seed)
    print(
        f"{a.run_dir}: success {out['success_mean']:.3f} per seed {['%.3f' % s for s in out['success']]}, "
        f"mean final distance {out['final_distance_mean']:.4f} m over {a.episodes} episodes per seed "
        f"(at {out['env_steps']:,} env steps); saved eval.json"
    )
