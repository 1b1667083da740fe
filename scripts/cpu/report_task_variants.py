"""FrankaSlide and FrankaPickAndPlace on the report dynamics (push's servo-held arm and body weld), variant by
variant, replayed against the report env's own transitions of the task (``mjx_push/reference/``) on MuJoCo C.

    python scripts/cpu/report_task_variants.py --task slide           # every variant at each default step
    python scripts/cpu/report_task_variants.py --task pick_and_place --only report_gripper --steps 0.004:125 \
        --backend mjx --every 4

Every variant drops the reach guard (the report env has none) and runs the report env's 0.5 s control period as
``timestep x n_substeps``. Slide also drops the elliptic cone and the puck's free-joint damping; its variants
choose the finger geometry (push's finger hull or the fast scene's capsule), the puck (cylinder or a convex
24-sided prism: MJX collides no cylinder with a mesh) and the puck-floor contact (the report env's condim 6 and
solimp, or push's). Pick-and-place gives the cube the report env's 0.1 kg and its Euler integrator and adds
finger pad-floor contacts; ``report_gripper`` gives the fingers the report env's servos (kp 500 N/m, kv 10 N s/m,
force limit 120 N, 15 g fingers, armature 0.1, no gravity compensation), ``fast_gripper`` keeps this package's
stiff fast-dynamics fingers. The figures are ``mjx-push fidelity``'s transition metrics over the recorded
transitions. The variants keep push's servos (velocity gain in the joints' damping); the shipped tasks are
``mesh_puck_euler`` at 4 ms x 125 and ``report_gripper`` at 4 ms x 80 with the report env's servo gains
(``scene.to_report_euler``, docs/ENV.md).
Not a test: a measurement for docs/ENV.md."""

from __future__ import annotations

import argparse
import time

import mujoco

from mjx_push.config import EnvConfig
from mjx_push.tasks import pick_and_place as pp
from mjx_push.tasks.scene import pair
from mjx_push.tasks.slide import REPORT_PUCK_SOLIMP, SLIDE, SlideEnv, prism
from mjx_push.tools import fidelity

KEYS = ("cube_disp_err_mm_p50", "cube_disp_err_mm_p90", "cube_ori_err_deg_p90", "disp_ratio_p50", "missed_push_share")


def slide_edits(capsule_fingers=False, mesh_puck=False, condim=6, report_contact=True, euler=False):
    def edit(spec: mujoco.MjSpec) -> None:
        spec.joint("object").damping = [0.0, 0.0, 0.0]
        if capsule_fingers:  # the fast scene's finger capsule instead of push's finger hull
            f = spec.geom("fingers_col")
            f.type, f.meshname, f.pos, f.size = mujoco.mjtGeom.mjGEOM_CAPSULE, "", [0, 0, 0.08], [0.01, 0.015, 0]
        if mesh_puck:
            spec.add_mesh(name="puck", uservert=prism())
            g = spec.geom("object")
            g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, "puck"
        p = pair(spec, "object_floor")
        p.condim = condim
        if report_contact:
            p.solimp = list(REPORT_PUCK_SOLIMP)
        if euler:
            spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER

    return edit


SLIDE_VARIANTS = {
    "capsule_condim6": dict(capsule_fingers=True, report_contact=False),
    "capsule_report_contact": dict(capsule_fingers=True),
    "capsule_report_contact_condim3": dict(capsule_fingers=True, condim=3),
    "mesh_puck": dict(mesh_puck=True),
    "mesh_puck_euler": dict(mesh_puck=True, euler=True),
}


def slide_env(variant: str, backend: str, timestep: float, n_substeps: int):
    edit = slide_edits(**SLIDE_VARIANTS[variant])

    class Variant(SlideEnv):
        task = SLIDE

        def edit_spec(self, spec):
            edit(spec)

    return Variant(EnvConfig(task="slide", backend=backend, timestep=timestep, n_substeps=n_substeps))


def pick_and_place_edits(report_gripper: bool, noslip: int):
    def edit(spec: mujoco.MjSpec) -> None:
        spec.delete(pair(spec, "fingers_floor"))
        pp.add_gripper(spec, pp.REPORT_FINGERS if report_gripper else pp.FAST_FINGERS, floor=True)
        spec.geom("object").mass = pp.REPORT_CUBE_MASS
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
        spec.option.noslip_iterations = noslip

    return edit


PICK_AND_PLACE_VARIANTS = {
    "report_gripper": dict(report_gripper=True, noslip=0),
    "report_gripper_noslip3": dict(report_gripper=True, noslip=3),
    "fast_gripper": dict(report_gripper=False, noslip=0),
}


def pick_and_place_env(variant: str, backend: str, timestep: float, n_substeps: int):
    edit = pick_and_place_edits(**PICK_AND_PLACE_VARIANTS[variant])

    class Variant(pp.PickAndPlaceEnv):
        def edit_spec(self, spec):
            edit(spec)

    return Variant(EnvConfig(task="pick_and_place", backend=backend, timestep=timestep, n_substeps=n_substeps))


# task: (variants, env builder, default timestep:n_substeps list)
TASKS = {
    "slide": (SLIDE_VARIANTS, slide_env, ["0.008:63", "0.004:125", "0.002:250"]),
    "pick_and_place": (
        PICK_AND_PLACE_VARIANTS,
        pick_and_place_env,
        ["0.008:63", "0.00625:80", "0.005:100", "0.004:125", "0.002:250"],
    ),
}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True, choices=list(TASKS))
    p.add_argument("--only", nargs="*", default=None, help="variants of the task (default: all)")
    p.add_argument("--steps", nargs="*", default=None, help="timestep:n_substeps (default: the task's list)")
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "mjx", "warp"])
    p.add_argument("--every", type=int, default=1, help="every n-th recorded transition")
    a = p.parse_args(argv)
    variants, env_for, steps = TASKS[a.task]
    only = a.only or list(variants)
    bad = [v for v in only if v not in variants]
    if bad:
        p.error(f"--only {bad[0]!r} is not a {a.task} variant; choose from {list(variants)}")
    ref = fidelity.load_transitions(a.every, a.task)
    print("| variant | physics step | " + " | ".join(KEYS) + " | free-move ee error p50 / p90 mm | replay s |")
    print("|---" * (len(KEYS) + 4) + "|")
    for step in a.steps or steps:
        ts, ns = step.split(":")
        for name in only:
            env = env_for(name, a.backend, float(ts), int(ns))
            t = time.perf_counter()
            m = fidelity.transition_metrics(ref, fidelity.replay(env, ref))
            cells = " | ".join(f"{m[k]:.3g}" for k in KEYS)
            ee = f"{m['free_ee_err_mm_p50']:.3g} / {m['free_ee_err_mm_p90']:.3g}"
            print(f"| {name} | {float(ts) * 1e3:g} ms x {ns} | {cells} | {ee} | {time.perf_counter() - t:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
