"""Evaluate a run's latest checkpoint: deterministic episodes, success rate and final distance.

    python -m agents.evaluate runs/<run dir> --episodes 100
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os

from mjx_push import xla_flags


def load_latest(run_dir: str):
    """(RunConfig, TrainState with a leading seed axis) of the run's latest checkpoint."""
    import jax

    from agents.checkpoint import Checkpointer
    from agents.run_config import load_run_config
    from agents.runner import build, seed_keys

    cfg = load_run_config(run_dir)
    ck = Checkpointer(run_dir, cfg.checkpoint)
    if ck.latest() is None:
        raise ValueError(f"{run_dir} has no checkpoint under {ck.dir}")
    _, fns = build(cfg)
    keys = seed_keys(cfg.seed, cfg.train.num_seeds)
    if cfg.checkpoint.save_buffer:  # shapes suffice
        template = jax.eval_shape(lambda k: fns["prefill"](fns["init"](k)), keys)
    else:  # the parts not saved come from a fresh start
        template = fns["prefill"](fns["init"](keys))
    ts, _ = ck.restore(template)
    ck.close()
    return cfg, ts


def evaluate_run(run_dir: str, episodes: int, seed: int = 0) -> dict:
    import jax
    import numpy as np

    from agents import make_agent
    from agents.loop import make_train
    from mjx_push import make_env

    cfg, ts = load_latest(run_dir)
    train_cfg = dataclasses.replace(cfg.train, eval_episodes=episodes)
    trainer = make_train(train_cfg, make_env(cfg.env), make_agent(cfg.agent))
    keys = jax.random.split(jax.random.PRNGKey(seed), cfg.train.num_seeds)
    m = jax.device_get(jax.jit(jax.vmap(trainer.evaluate))(ts.agent, keys))
    out = {
        "run_dir": run_dir,
        "episodes_per_seed": episodes,
        "env_steps": int(np.asarray(ts.env_steps)[0]),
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


if __name__ == "__main__":
    main()
