"""The report env's scripted slide and pick-and-place policies (``report_scripts.py``) run in this package's envs
through their Gymnasium ids, as ``record_report_env.py`` ran them in the report env: 100 episodes each (reset
seeds 1000-1099), success = the episode terminated on success before its 50 steps. Prints each task's success rate
and mean episode length beside the report env's (``mjx_push/reference/slide_pick_and_place_figures.json``).
The resets differ (this package draws its own cubes and goals from the seed), so only the rates compare.

    python scripts/interop/scripted_in_mjx_push.py [--episodes 100] [--backend mujoco] [--tasks slide pick_and_place]

Not a test: a measurement for docs/ENV.md."""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym
import numpy as np
from report_scripts import SCRIPTS  # this directory's: the scripted policies

import mjx_push  # noqa: F401  (registers the mjx_push/ ids)
from mjx_push.tools.reference import REFERENCE_DIR

IDS = {"slide": "mjx_push/FrankaSlideSparse-v0", "pick_and_place": "mjx_push/FrankaPickAndPlaceSparse-v0"}


def play(env, task: str, seed: int) -> tuple[bool, int]:
    """One episode of the task's scripted policy from ``reset(seed=seed)``: (success, steps taken)."""
    obs, _ = env.reset(seed=seed)
    script, t = SCRIPTS[task](), 0
    while True:
        obs, _, term, trunc, info = env.step(np.asarray(script(None, obs), np.float32))
        t += 1
        if term or trunc:
            return bool(info["is_success"]), t


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--backend", default="mujoco", help="env.backend of this package's env")
    p.add_argument("--tasks", nargs="+", default=list(IDS), choices=list(IDS))
    a = p.parse_args(argv)
    with open(os.path.join(REFERENCE_DIR, "slide_pick_and_place_figures.json")) as f:
        ref = json.load(f)
    print("| task | this package: success | mean episode length | report env: success | mean episode length | s |")
    print("| --- | --- | --- | --- | --- | --- |")
    for task in a.tasks:
        env, t0 = gym.make(IDS[task], backend=a.backend), time.perf_counter()
        runs = [play(env, task, 1000 + i) for i in range(a.episodes)]
        env.close()
        r = ref[task]["scripted"]
        print(
            f"| {task} | {np.mean([s for s, _ in runs]):.2f} | {np.mean([n for _, n in runs]):.2f} | "
            f"{r['success_rate']:.2f} | {r['mean_episode_length']:.2f} | {time.perf_counter() - t0:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
