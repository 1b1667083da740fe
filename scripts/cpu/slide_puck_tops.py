"""FrankaSlide's prism puck (MJX's stand-in for the report env's cylinder) with a top that turns a press into a
sideways push, replayed on MuJoCo C (its native convex collision) against the slide SAC policy's own report-env
episodes and against the shipped slide reference (docs/ENV.md, "Slide's learned strikes replayed"):

    python scripts/cpu/slide_puck_tops.py                    # every variant
    python scripts/cpu/slide_puck_tops.py flat cone_10mm

Variants: ``flat`` (MJX's stand-in prism), ``cone_<d>mm`` (the prism's side ``d`` below a centre apex),
``chamfer_10mm``.
One JSON line per variant: contact steps, object displacement error p50 / p90, missed strikes, tipped contact steps.
"""

from __future__ import annotations

import json
import sys

import numpy as np

import mjx_push.tasks.slide as slide
from mjx_push import EnvConfig, make_env
from mjx_push.tools.fidelity import replay, transition_metrics
from mjx_push.tools.reference import load_transitions

LEARNED = "docs/results/slide_gpu_sac/report_env_policy_s0_transitions.npz"
KEYS = ("contact_steps", "cube_disp_err_mm_p50", "cube_disp_err_mm_p90", "missed_push_share", "tipped_share_contact")


def capped(drop: float = 0.0, chamfer: float = 0.0):
    """``slide.prism`` with its top ``drop`` below a centre apex, or chamfered by ``chamfer`` (m)."""

    def prism(sides=slide.PUCK_SIDES, radius=slide.PUCK_RADIUS, half_height=slide.PUCK_HALF_HEIGHT):
        a = np.arange(sides) * 2 * np.pi / sides
        ring = np.stack([np.cos(a), np.sin(a)], 1)
        bottom = np.c_[radius * ring, np.full(sides, -half_height)]
        if drop:
            top = [np.c_[radius * ring, np.full(sides, half_height - drop)], np.array([[0.0, 0.0, half_height]])]
        else:
            top = [
                np.c_[radius * ring, np.full(sides, half_height - chamfer)],
                np.c_[(radius - chamfer) * ring, np.full(sides, half_height)],
            ]
        return np.concatenate([bottom, *top]).ravel().tolist()

    return prism


VARIANTS = {
    "flat": slide.prism,
    "cone_5mm": capped(drop=0.005),
    "cone_10mm": capped(drop=0.01),
    "cone_20mm": capped(drop=0.02),
    "chamfer_10mm": capped(chamfer=0.01),
}


def main(names) -> None:
    for name in names or list(VARIANTS):
        slide.prism = VARIANTS[name]
        env = make_env(EnvConfig(task="slide", backend="mujoco"))
        env = env.with_engine(env.mjx_model)  # the prism on MuJoCo C
        out = {}
        for tag, path, every in (("learned", LEARNED, 1), ("shipped", None, 2)):
            ref = load_transitions(every, "slide", path)
            m = transition_metrics(ref, replay(env, ref))
            out[tag] = {k: round(m[k], 4) for k in KEYS}
        print(name, json.dumps(out), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
