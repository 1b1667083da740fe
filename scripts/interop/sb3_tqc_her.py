r"""SB3 TQC + HER at the report's Table 1 settings on a Gymnasium goal env, for a side-by-side of
mjx_push's env and the report env (panda_mujoco_gym). Runs in either's environment:

    python scripts/interop/sb3_tqc_her.py --module mjx_push --env-id mjx_push/FrankaPushSparse-v0 \
        --env-kwarg backend=mjx --steps 10000
    python scripts/interop/sb3_tqc_her.py --module mjx_push --env-id mjx_push/FrankaPushSparse-v0 \
        --env-kwarg backend=mjx --num-envs 4 --steps 10000
    python scripts/interop/sb3_tqc_her.py --module panda_mujoco_gym --env-id FrankaPushSparse-v0 --steps 10000

Table 1: batch 512, buffer 1e6, Adam lr 1e-3, tau 0.05, gamma 0.95, MLP [256, 256, 256], HER future
k = 4, one gradient step per env step; SB3's other defaults (learning_starts 100, TQC's 2 critics x
25 quantiles, 2 quantiles dropped per critic, entropy coefficient auto). --num-envs N > 1 (mjx_push
only) trains on the batched env through mjx_push.sb3 with N gradient steps per vector step, and
learning_starts 51 N (HER samples only once an episode has ended in every slot). Prints
one JSON line: eval success over --eval-episodes deterministic episodes, wall-clock, env steps/s, versions.
"""

import argparse
import importlib
import json
import platform
import sys
import time

import gymnasium as gym
import torch
from sb3_contrib import TQC
from stable_baselines3 import HerReplayBuffer


def evaluate(model, env, episodes: int, seed: int) -> float:
    wins = 0
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        success = False
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, term, trunc, info = env.step(action)
            success |= bool(info["is_success"])
            if term or trunc:
                break
        wins += success
    return wins / episodes


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--module", required=True, help="the package that registers --env-id")
    p.add_argument("--env-id", required=True)
    p.add_argument("--steps", type=int, default=10_000, help="env steps of training")
    p.add_argument("--num-envs", type=int, default=1, help="> 1: mjx_push's batched env through mjx_push.sb3")
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument(
        "--env-kwarg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an env setting for gymnasium.make (mjx_push: an EnvConfig field, e.g. backend=mjx)",
    )
    a = p.parse_args(argv)
    importlib.import_module(a.module)  # registers its env ids
    env_kw = dict(kv.split("=", 1) for kv in a.env_kwarg)
    torch.set_num_threads(a.threads)
    if a.num_envs > 1:
        from mjx_push.sb3 import make_sb3_vec_env

        env = make_sb3_vec_env(a.env_id, num_envs=a.num_envs, **env_kw)
    else:
        env = gym.make(a.env_id, **env_kw)
    model = TQC(
        "MultiInputPolicy",
        env,
        seed=a.seed,
        device="cpu",
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        batch_size=512,
        buffer_size=1_000_000,
        learning_rate=1e-3,
        tau=0.05,
        gamma=0.95,
        policy_kwargs=dict(net_arch=[256, 256, 256]),
        train_freq=1,
        gradient_steps=a.num_envs,
        learning_starts=max(100, 51 * a.num_envs),
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=a.steps)
    wall = time.perf_counter() - t0
    eval_env = gym.make(a.env_id, **env_kw)
    t1 = time.perf_counter()
    success = evaluate(model, eval_env, a.eval_episodes, seed=10_000 + a.seed)
    versions = {"python": platform.python_version(), "torch": torch.__version__}
    for name in ("stable_baselines3", "sb3_contrib", "gymnasium", "mujoco", "jax", "gymnasium_robotics"):
        try:
            versions[name] = importlib.import_module(name).__version__
        except ImportError:
            pass
    print(
        json.dumps(
            {
                "env_id": a.env_id,
                "env_kwargs": env_kw,
                "module": a.module,
                "num_envs": a.num_envs,
                "steps": model.num_timesteps,
                "seed": a.seed,
                "train_wall_s": round(wall, 1),
                "env_steps_per_s": round(model.num_timesteps / wall, 1),
                "eval_episodes": a.eval_episodes,
                "eval_success": success,
                "eval_wall_s": round(time.perf_counter() - t1, 1),
                "cpu": platform.processor() or platform.machine(),
                "torch_threads": a.threads,
                "versions": versions,
                "argv": sys.argv[1:],
            }
        )
    )


if __name__ == "__main__":
    main()
