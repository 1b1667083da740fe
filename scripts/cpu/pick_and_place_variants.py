"""FrankaPickAndPlace on the report dynamics (push's servo-held arm and body weld) with the report env's gripper,
replayed against the report env's own pick-and-place transitions
(``mjx_push/reference/franka_pick_and_place_transitions.npz``) on MuJoCo C.

    python scripts/cpu/pick_and_place_variants.py
    python scripts/cpu/pick_and_place_variants.py --only report_gripper --steps 0.004:125 --backend mjx

Every variant drops the reach guard (the report env has none), gives the cube the report env's 0.1 kg and its
Euler integrator, adds finger pad-floor contacts and runs the report env's 0.5 s control period as ``timestep x
n_substeps``; ``report_gripper`` gives the fingers the report env's servos (kp 500 N/m, kv 10 N s/m, force
limit 120 N, 15 g fingers, armature 0.1, no gravity compensation), ``fast_gripper`` keeps this package's stiff
fast-dynamics fingers. The figures are ``mjx-push fidelity``'s transition metrics over every recorded transition.
Not a test: a measurement for docs/ENV.md."""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from mjx_push.config import EnvConfig
from mjx_push.tasks import pick_and_place as pp
from mjx_push.tasks.franka import FrankaEnv
from mjx_push.tasks.scene import pair
from mjx_push.tools import fidelity

KEYS = ("cube_disp_err_mm_p50", "cube_disp_err_mm_p90", "cube_ori_err_deg_p90", "disp_ratio_p50", "missed_push_share")
REPORT_FINGERS = dict(kp=500.0, kv=10.0, force=120.0, mass=0.015, armature=0.1)


def edits(report_gripper: bool, noslip: int):
    def edit(spec: mujoco.MjSpec) -> None:
        spec.delete(pair(spec, "fingers_floor"))
        pp.add_gripper(spec)
        spec.geom("object").mass = 0.1
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
        spec.option.noslip_iterations = noslip
        for side in ("left", "right"):
            spec.add_pair(name=f"pad_{side}_floor", geomname1=f"pad_{side}", geomname2="floor", condim=3)
            if report_gripper:
                f = REPORT_FINGERS
                a = spec.actuator(f"finger_{side}")
                a.set_to_position(kp=f["kp"], kv=f["kv"])
                a.forcerange = [-f["force"], f["force"]]
                spec.joint(f"finger_{side}").armature = f["armature"]
                spec.body(f"finger_{side}").gravcomp = 0.0
                spec.geom(f"pad_{side}").mass = f["mass"]

    return edit


VARIANTS = {
    "report_gripper": dict(report_gripper=True, noslip=0),
    "report_gripper_noslip3": dict(report_gripper=True, noslip=3),
    "fast_gripper": dict(report_gripper=False, noslip=0),
}


def env_for(variant: str, backend: str, timestep: float, n_substeps: int):
    edit = edits(**VARIANTS[variant])

    class Variant(pp.PickAndPlaceEnv):
        task = dataclasses.replace(pp.PICK_AND_PLACE, dynamics="report", reach_r_max=None)

        def __init__(self, cfg):  # PickAndPlaceEnv refuses the report dynamics: these are what would replace it
            FrankaEnv.__init__(self, cfg)
            m, sides = self.mj_model, ("left", "right")
            self._finger_qadr = np.array([int(m.jnt_qposadr[m.joint(f"finger_{s}").id]) for s in sides])
            self._finger_act = np.array([int(m.actuator(f"finger_{s}").id) for s in sides])
            self._finger_vadr = np.array([int(m.jnt_dofadr[m.joint(f"finger_{s}").id]) for s in sides])

        def edit_spec(self, spec):
            edit(spec)

    return Variant(EnvConfig(task="pick_and_place", backend=backend, timestep=timestep, n_substeps=n_substeps))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    p.add_argument(
        "--steps", nargs="*", default=["0.008:63", "0.00625:80", "0.005:100", "0.004:125", "0.002:250"],
        help="timestep:n_substeps",
    )  # fmt: skip
    p.add_argument("--backend", default="mujoco", choices=["mujoco", "mjx", "warp"])
    p.add_argument("--every", type=int, default=1, help="every n-th recorded transition")
    a = p.parse_args(argv)
    ref = fidelity.load_transitions(a.every, "pick_and_place")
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
