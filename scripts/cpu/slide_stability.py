"""FrankaSlide under random actions: how often a control step is a physics fault (the env's ``nonfinite``: on MuJoCo
C a state MuJoCo reset for a bad acceleration) and how often the puck is off the floor, for variants of the report
dynamics' step and the puck-floor contact (docs/ENV.md, "Slide under random actions"):

    python scripts/cpu/slide_stability.py                                   # the shipped slide (4 ms x 125, condim 6)
    python scripts/cpu/slide_stability.py --timestep 0.002 --substeps 250 --condim 4

64 envs, uniform random actions in [-1, 1], ``--episodes`` batches of 50-step episodes, PRNG seed 0. Prints one line.
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

import mjx_push.tasks.slide as slide
from mjx_push.config import EnvConfig


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timestep", type=float, default=None, help="physics step, s (default: the task's)")
    p.add_argument("--substeps", type=int, default=None, help="physics steps per control step")
    p.add_argument("--condim", type=int, default=None, choices=[1, 3, 4, 6], help="puck-floor contact dimension")
    p.add_argument("--sides", type=int, default=None, help="the prism puck's sides (default 24)")
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "mjx", "warp"])
    p.add_argument("--episodes", type=int, default=6, help="batches of 64 episodes")
    a = p.parse_args(argv)

    shipped = slide.report_puck

    def puck(spec):
        shipped(spec)
        if a.sides:
            spec.mesh("puck").uservert = slide.prism(a.sides)
        if a.condim:
            slide.pair(spec, "object_floor").condim = a.condim

    slide.report_puck = puck
    env = slide.SlideEnv(EnvConfig(task="slide", backend=a.backend, timestep=a.timestep, n_substeps=a.substeps))
    reset, step = jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))
    key, batch, t = jax.random.PRNGKey(0), 64, time.time()
    steps = faults = lifted = 0
    for _ in range(a.episodes):
        key, k = jax.random.split(key)
        s, alive = reset(jax.random.split(k, batch)), np.ones(batch, bool)
        for _ in range(env.episode_length):  # an episode ends at a fault or a success, as in training
            key, k = jax.random.split(key)
            s = step(s, jax.random.uniform(k, (batch, env.action_size), minval=-1.0, maxval=1.0))
            z = np.asarray(s.obs["achieved_goal"])[:, 2]
            steps += int(alive.sum())
            faults += int(np.sum(np.asarray(s.info["nonfinite"]) & alive))
            lifted += int(np.sum((np.abs(z - slide.PUCK_HALF_HEIGHT) > 0.02) & alive))
            alive &= ~np.asarray(s.terminated)
    eps = a.episodes * batch
    print(
        f"slide {a.backend} {env.timestep * 1e3:g} ms x {env.n_substeps}, condim {a.condim or 6}, "
        f"{a.sides or slide.PUCK_SIDES} sides: {eps} episodes of random actions, {steps} control steps; episodes "
        f"ended by a physics fault {faults} ({100 * faults / eps:.1f} %), steps with the puck > 2 cm off its resting "
        f"height {lifted} ({100 * lifted / steps:.2f} %), {time.time() - t:.0f} s"
    )


if __name__ == "__main__":
    main()
