"""FrankaSlide: strike a 6 cm puck over a low-friction floor to a goal beyond the arm's reach (the report's
``FrankaSlideSparse-v0``): the report dynamics at the report env's 0.5 s control period as its 250 x 2 ms steps,
with its cylinder puck and puck-floor contact, its Euler integration and its servos' velocity gains, no reach guard.
MuJoCo C steps that model; MJX's engines, which cannot collide the cylinder with the hand, step a prism in its place
(``SlideEnv.mjx_stand_in``). ``env.dynamics=fast`` gives the fast scene's slide (docs/ENV.md)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from mjx_push.tasks.franka import FrankaEnv
from mjx_push.tasks.scene import REACH_R_MAX, REACH_Z_MAX, TaskSpec, pair, to_report_euler

PUCK_RADIUS = 0.03  # m
PUCK_HALF_HEIGHT = 0.03  # m
# the report env's puck-floor contact (its slide.xml, on puck and floor): condim 6 and this solimp
REPORT_PUCK_SOLIMP = (0.0, 0.95, 0.001, 0.5, 2.0)
REPORT_PUCK_CONDIM = 6
# MJX's stand-in puck: a convex prism (MJX's JAX implementation collides no cylinder with push's finger hull), condim
# 4: rolling friction at the prism's edges tips it under wild strikes (docs/ENV.md, "Slide under random actions")
PUCK_SIDES = 24
PUCK_FLOOR_CONDIM = 4

SLIDE_FAST = TaskSpec(
    name="slide",
    object_type="cylinder",
    object_size=(PUCK_RADIUS, PUCK_HALF_HEIGHT),
    object_z=PUCK_HALF_HEIGHT,
    floor_friction=0.04,
    finger_friction=1.0,
    goal_xy_low=(0.85, -0.15),
    goal_xy_high=(1.15, 0.15),
    elliptic_cone=True,
    reach_r_max=REACH_R_MAX,
    reach_z_max=REACH_Z_MAX,
    dynamics="fast",
)
SLIDE = dataclasses.replace(
    SLIDE_FAST, elliptic_cone=False, reach_r_max=None, dynamics="report", report_step=(0.002, 250), fast=SLIDE_FAST
)


def prism(sides: int = PUCK_SIDES, radius: float = PUCK_RADIUS, half_height: float = PUCK_HALF_HEIGHT) -> list:
    """Vertices (flat) of a convex prism of ``sides`` sides around the z axis."""
    a = np.arange(sides) * 2 * np.pi / sides
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], 1)
    top, bottom = np.c_[ring, np.full(sides, half_height)], np.c_[ring, np.full(sides, -half_height)]
    return np.concatenate([bottom, top]).ravel().tolist()


def report_puck(spec: mujoco.MjSpec) -> None:
    """The report env's puck on push's scene: a cylinder, undamped, with the report env's floor contact, collided
    as the report env's MuJoCo 2.3.3 collides convex pairs (libccd's MPR: MuJoCo's native CCD off), where the hand
    strikes it (docs/ENV.md, "Slide's learned strikes replayed")."""
    spec.joint("object").damping = [0.0, 0.0, 0.0]
    p = pair(spec, "object_floor")
    p.condim = REPORT_PUCK_CONDIM
    p.solimp = list(REPORT_PUCK_SOLIMP)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)


def prism_puck(spec: mujoco.MjSpec) -> None:
    """MJX's stand-in for ``report_puck``: the prism ``prism()`` in the cylinder's place, condim 4, the native CCD
    flag cleared (MJX-Warp reads it: it would collide box pairs another way)."""
    spec.add_mesh(name="puck", uservert=prism())
    g = spec.geom("object")
    g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, "puck"
    pair(spec, "object_floor").condim = PUCK_FLOOR_CONDIM
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)


class SlideEnv(FrankaEnv):
    """FrankaSlide (observation 18, action 3)."""

    task = SLIDE

    def edit_spec(self, spec: mujoco.MjSpec) -> None:
        if self.dynamics.name == "report":
            report_puck(spec)
            to_report_euler(spec)

    def mjx_stand_in(self, spec: mujoco.MjSpec) -> bool:
        if self.dynamics.name != "report":
            return False
        prism_puck(spec)
        return True
