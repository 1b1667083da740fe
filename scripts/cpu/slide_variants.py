"""FrankaSlide on the report dynamics (push's servo-held arm and body weld), variant by variant, replayed against
the report env's own slide transitions (``mjx_push/reference/franka_slide_transitions.npz``) on MuJoCo C.

    python scripts/cpu/slide_variants.py                       # every variant at 8, 4 and 2 ms per physics step
    python scripts/cpu/slide_variants.py --only mesh_puck --steps 0.004:125 --backend mjx

Each variant edits the slide scene's MjSpec after the report dynamics are applied; every one drops the reach
guard and the elliptic cone (the report env has neither) and the puck's free-joint damping, and runs the report
env's 0.5 s control period as ``timestep x n_substeps``. The figures are ``mjx-push fidelity``'s transition
metrics over every recorded transition. Not a test: a measurement for docs/ENV.md."""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from mjx_push.config import EnvConfig
from mjx_push.tasks.scene import pair
from mjx_push.tasks.slide import SLIDE, SlideEnv
from mjx_push.tools import fidelity

# the report env's puck-floor contact (its slide.xml: condim 6 on the puck, solimp on puck and floor)
REPORT_SOLIMP = [0.0, 0.95, 0.001, 0.5, 2.0]
KEYS = ("cube_disp_err_mm_p50", "cube_disp_err_mm_p90", "cube_ori_err_deg_p90", "disp_ratio_p50", "missed_push_share")


def prism(sides: int, radius: float = 0.03, half_height: float = 0.03) -> list:
    """Vertices of a convex prism standing in for the puck cylinder (MJX collides no cylinder with a mesh)."""
    a = np.arange(sides) * 2 * np.pi / sides
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], 1)
    top, bottom = np.c_[ring, np.full(sides, half_height)], np.c_[ring, np.full(sides, -half_height)]
    return np.concatenate([bottom, top]).ravel().tolist()


def edits(capsule_fingers=False, mesh_puck=False, condim=6, report_contact=True, euler=False):
    def edit(spec: mujoco.MjSpec) -> None:
        spec.joint("object").damping = [0.0, 0.0, 0.0]
        if capsule_fingers:  # the fast scene's finger capsule instead of push's finger hull
            f = spec.geom("fingers_col")
            f.type, f.meshname, f.pos, f.size = mujoco.mjtGeom.mjGEOM_CAPSULE, "", [0, 0, 0.08], [0.01, 0.015, 0]
        if mesh_puck:
            spec.add_mesh(name="puck", uservert=prism(24))
            g = spec.geom("object")
            g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, "puck"
        p = pair(spec, "object_floor")
        p.condim = condim
        if report_contact:
            p.solimp = REPORT_SOLIMP
        if euler:
            spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER

    return edit


VARIANTS = {
    "capsule_condim6": dict(capsule_fingers=True, report_contact=False),
    "capsule_report_contact": dict(capsule_fingers=True),
    "capsule_report_contact_condim3": dict(capsule_fingers=True, condim=3),
    "mesh_puck": dict(mesh_puck=True),
    "mesh_puck_euler": dict(mesh_puck=True, euler=True),
}


def env_for(variant: str, backend: str, timestep: float, n_substeps: int):
    edit = edits(**VARIANTS[variant])

    class Variant(SlideEnv):
        task = dataclasses.replace(SLIDE, dynamics="report", reach_r_max=None, elliptic_cone=False)

        def edit_spec(self, spec):
            edit(spec)

    return Variant(EnvConfig(task="slide", backend=backend, timestep=timestep, n_substeps=n_substeps))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument("--steps", nargs="*", default=["0.008:63", "0.004:125", "0.002:250"], help="timestep:n_substeps")
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "mjx", "warp"])
    p.add_argument("--every", type=int, default=1, help="every n-th recorded transition")
    a = p.parse_args(argv)
    ref = fidelity.load_transitions(a.every, "slide")
    print("| variant | physics step | " + " | ".join(KEYS) + " | free-move ee error p50 / p90 mm | replay s |")
    print("|---" * (len(KEYS) + 4) + "|")
    for step in a.steps:
        ts, ns = step.split(":")
        for name in a.only:
            env = env_for(name, a.backend, float(ts), int(ns))
            t = time.perf_counter()
            m = fidelity.transition_metrics(ref, fidelity.replay(env, ref))
            cells = " | ".join(f"{m[k]:.3g}" for k in KEYS)
            ee = f"{m['free_ee_err_mm_p50']:.3g} / {m['free_ee_err_mm_p90']:.3g}"
            print(f"| {name} | {float(ts) * 1e3:g} ms x {ns} | {cells} | {ee} | {time.perf_counter() - t:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
