"""Evaluate a run's latest checkpoint: deterministic episodes, success rate and final distance.

    python -m agents.evaluate runs/<run dir> --episodes 100
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

from agents.errors import UsageError
from mjx_push import xla_flags


def _state_template(cfg, env):
    """ShapeDtypeStructs of a run's TrainState on this machine's first device, built without the
    devices the run trained on: (S, ...) leaves, or (D, S, ...) for a data-parallel run."""
    import jax

    from agents import make_agent
    from agents.loop import make_train
    from agents.parallel import AXIS, local_config
    from agents.runner import seed_keys
    from agents.sweep import apply as apply_sweep

    d = cfg.train.num_devices
    if d == 0:
        raise UsageError("train.num_devices=0 in the run's config.json (runs from before 2026-12-14 did not store "
                         "the device count they used): set it there to that count")
    local = cfg.train if d == 1 else local_config(cfg.train, d)
    agent_cfg = cfg.agent if d == 1 else dataclasses.replace(cfg.agent, axis_name=AXIS)
    trainer = make_train(local, env, make_agent(agent_cfg))
    shapes = jax.eval_shape(lambda k: jax.vmap(trainer.prefill)(apply_sweep(jax.vmap(trainer.init)(k), cfg.sweep)),
                            seed_keys(cfg.seed, cfg.train.num_seeds))
    dev = jax.sharding.SingleDeviceSharding(jax.devices()[0])
    lead = () if d == 1 else (d,)
    return jax.tree.map(lambda x: jax.ShapeDtypeStruct(lead + x.shape, x.dtype, sharding=dev), shapes)


def check_seed_index(seed_index: int, num_seeds: int) -> None:
    if not 0 <= seed_index < num_seeds:
        raise UsageError(f"--seed-index={seed_index} is not allowed; the run has {num_seeds} seed(s) (0..{num_seeds - 1})")


def load_agent(run_dir: str):
    """(RunConfig, agent state with a leading seed axis, env steps per seed) of the latest checkpoint,
    on this machine's first device, whatever devices the run trained on: a data-parallel run's
    replicated parameters are taken from its first device and its env steps summed over devices."""
    from agents.run_config import load_run_config
    from mjx_push import make_env

    cfg = load_run_config(run_dir)
    return (cfg, *_restore_agent(run_dir, cfg, make_env(cfg.env)))


def _restore_agent(run_dir: str, cfg, env):
    """load_agent's (agent state, env steps) for a run whose config and env are built already
    (a push env build settles MuJoCo for ~2 s, so a caller that needs the env builds it once)."""
    import jax
    import jax.numpy as jnp

    from agents.checkpoint import Checkpointer

    ck = Checkpointer(run_dir, cfg.checkpoint)
    try:
        if ck.latest() is None:
            raise UsageError(f"{run_dir} has no checkpoint under {ck.dir}")
        agent, env_steps = ck.restore_agent(_state_template(cfg, env))
    finally:
        ck.close()
    if cfg.train.num_devices == 1:
        return agent, env_steps
    return jax.tree.map(lambda x: x[0], agent), jnp.sum(env_steps, axis=0)


def evaluate_run(run_dir: str, episodes: int, seed: int = 0) -> dict:
    import jax
    import numpy as np

    from agents import make_agent
    from agents.loop import make_train
    from agents.run_config import load_run_config
    from mjx_push import make_env

    cfg = load_run_config(run_dir)
    env = make_env(cfg.env)
    agent_state, env_steps = _restore_agent(run_dir, cfg, env)
    train_cfg = dataclasses.replace(cfg.train, eval_episodes=episodes, num_devices=1)
    trainer = make_train(train_cfg, env, make_agent(cfg.agent))
    keys = jax.random.split(jax.random.PRNGKey(seed), cfg.train.num_seeds)
    m = jax.device_get(jax.jit(jax.vmap(trainer.evaluate))(agent_state, keys))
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


if __name__ == "__main__":
    from agents import cli

    sys.exit(cli.run(main))
