"""FrankaSlide: strike a 6 cm puck over a low-friction floor to a goal beyond the arm's reach (the report's
``FrankaSlideSparse-v0``): the report dynamics at the report env's 0.5 s control period as its 250 x 2 ms steps,
with its puck-floor contact, its Euler integration and its servos' velocity gains, no reach guard.
``env.dynamics=fast`` gives the fast scene's slide (docs/ENV.md)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from mjx_push.tasks.franka import FrankaEnv
from mjx_push.tasks.scene import REACH_R_MAX, REACH_Z_MAX, TaskSpec, pair, to_report_euler

PUCK_RADIUS = 0.03  # m
PUCK_HALF_HEIGHT = 0.03  # m
PUCK_SIDES = 24  # the puck as a convex prism: MJX collides no cylinder with a mesh (push's finger hull)
# the report env's puck-floor solimp (its slide.xml, on puck and floor); condim 4 where its puck has 6: rolling
# friction at the prism's edges tips it under wild strikes (docs/ENV.md, "Slide under random actions")
REPORT_PUCK_SOLIMP = (0.0, 0.95, 0.001, 0.5, 2.0)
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
    """The report env's puck on push's scene: a prism, undamped, with the report env's floor contact (condim 4)."""
    spec.add_mesh(name="puck", uservert=prism())
    g = spec.geom("object")
    g.type, g.meshname = mujoco.mjtGeom.mjGEOM_MESH, "puck"
    spec.joint("object").damping = [0.0, 0.0, 0.0]
    p = pair(spec, "object_floor")
    p.condim = PUCK_FLOOR_CONDIM
    p.solimp = list(REPORT_PUCK_SOLIMP)


class SlideEnv(FrankaEnv):
    """FrankaSlide (observation 18, action 3)."""

    task = SLIDE

    def edit_spec(self, spec: mujoco.MjSpec) -> None:
        if self.dynamics.name == "report":
            report_puck(spec)
            to_report_euler(spec)
