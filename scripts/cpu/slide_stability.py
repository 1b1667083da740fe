"""FrankaSlide under random actions: how often a control step is a physics fault (the env's ``nonfinite``: on MuJoCo
C a state MuJoCo reset for a bad acceleration) and how often the puck is off the floor, for variants of the report
dynamics' step and the puck-floor contact (docs/ENV.md, "Slide under random actions"):

    python scripts/cpu/slide_stability.py                                   # the shipped slide on MuJoCo C
    python scripts/cpu/slide_stability.py --puck prism --condim 6 --timestep 0.004 --substeps 125

``--puck prism`` steps MJX's stand-in (the 24-sided prism, condim 4, native convex collision) on MuJoCo C as well;
``--condim`` and ``--sides`` edit the puck stepped. 64 envs, uniform random actions in [-1, 1], ``--episodes``
batches of 50-step episodes, PRNG seed 0. Prints one line.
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
    p.add_argument("--sides", type=int, default=None, help="the prism puck's sides (default 24; --puck prism)")
    p.add_argument("--puck", default="shipped", choices=["shipped", "prism"], help="the engine's model or the prism")
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "mjx", "warp"])
    p.add_argument("--episodes", type=int, default=6, help="batches of 64 episodes")
    a = p.parse_args(argv)

    def edit(spec):
        if a.sides:
            spec.mesh("puck").uservert = slide.prism(a.sides)
        if a.condim:
            slide.pair(spec, "object_floor").condim = a.condim

    env = slide.SlideEnv(EnvConfig(task="slide", backend=a.backend, timestep=a.timestep, n_substeps=a.substeps))
    spec = env.spec()
    prism = a.puck == "prism" or env.backend != "mujoco"  # MJX's engines step the stand-in: the edits go on it
    if prism:
        env.mjx_stand_in(spec)
    edit(spec)
    model = spec.compile()
    env = env.with_engine(model)
    puck = f"{a.sides or slide.PUCK_SIDES}-sided prism" if prism else "cylinder"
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
        f"slide {a.backend} {env.timestep * 1e3:g} ms x {env.n_substeps}, {puck}, condim "
        f"{model.pair('object_floor').dim[0]}: {eps} episodes of random actions, {steps} control steps; episodes "
        f"ended by a physics fault {faults} ({100 * faults / eps:.1f} %), steps with the puck > 2 cm off its resting "
        f"height {lifted} ({100 * lifted / steps:.2f} %), {time.time() - t:.0f} s"
    )


if __name__ == "__main__":
    main()
