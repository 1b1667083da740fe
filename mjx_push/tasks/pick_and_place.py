"""FrankaPickAndPlace: carry the cube to a goal on the floor or up to 0.2 m above it (the report's
``FrankaPickAndPlaceSparse-v0``). Observation 19 (finger width after the ee velocity), action 4 (finger width);
two slide fingers on position servos. The report dynamics with the report env's 0.1 kg cube, finger servos,
pad-floor contacts, Euler integration and arm servos, no reach guard; ``env.dynamics=fast`` gives the fast scene's
stiff fingers and 1 kg cube (docs/ENV.md)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_push.tasks.franka import XY_HIGH, XY_LOW, FrankaEnv
from mjx_push.tasks.scene import CUBE_HALF_SIZE, REACH_R_MAX, REACH_Z_MAX, TaskSpec, pair, to_report_euler

PICK_AND_PLACE_FAST = TaskSpec(
    name="pick_and_place",
    object_type="box",
    object_size=(CUBE_HALF_SIZE,) * 3,
    object_z=CUBE_HALF_SIZE,
    floor_friction=1.0,
    finger_friction=1.0,
    goal_xy_low=tuple(XY_LOW),
    goal_xy_high=tuple(XY_HIGH),
    reach_r_max=REACH_R_MAX,
    reach_z_max=REACH_Z_MAX,
    weld_damping=0.8,  # less weld overshoot: 0.6's jerks shake a held cube loose (docs/ENV.md)
    dynamics="fast",
)
PICK_AND_PLACE = dataclasses.replace(
    PICK_AND_PLACE_FAST, reach_r_max=None, dynamics="report", report_step=(0.004, 80), fast=PICK_AND_PLACE_FAST
)
REPORT_CUBE_MASS = 0.1  # kg
GOAL_Z_MAX = 0.2  # air goals: centre height CUBE_HALF_SIZE + U(0, GOAL_Z_MAX), m
GOAL_SURFACE_PROB = 0.3  # share of goals on the surface
FINGER_MAX = 0.04  # per finger, m: the finger width (gap between the pads) is 0 .. 2 * FINGER_MAX
FINGER_WIDTH_STEP = 0.2  # m of target-width change per unit action (panda-gym's rule)


@dataclasses.dataclass(frozen=True)
class Fingers:
    """Each finger's position servo and body."""

    kp: float  # N/m position gain
    kv: float  # N s/m velocity gain
    force: float  # N, actuator force limit
    mass: float  # kg of the pad
    armature: float  # kg, the slide joint's armature (reflected inertia of the finger drive)
    gravcomp: float  # gravity compensation of the finger body


REPORT_FINGERS = Fingers(kp=500.0, kv=10.0, force=120.0, mass=0.015, armature=0.1, gravcomp=0.0)  # the report env's
# fast: stiff, heavy fingers that do not yield under a jerked cube (docs/ENV.md): omega dt 0.45, damping ratio ~0.9
FAST_FINGERS = Fingers(kp=10000.0, kv=400.0, force=300.0, mass=0.02, armature=5.0, gravcomp=1.0)
PAD_HALF = (0.01, 0.005, 0.015)  # box pad half-sizes (along x, across the grip, z), m
PAD_FRICTION = 1.0


def add_gripper(spec: mujoco.MjSpec, fingers: Fingers = FAST_FINGERS, floor: bool = False) -> None:
    """Two slide fingers for the locked hull, box pads ending at the ee centre, each with a servo and a pad-cube
    contact (and a pad-floor one where ``floor``)."""
    spec.delete(pair(spec, "fingers_object"))
    spec.delete(spec.geom("fingers_col"))
    hand = spec.body("hand")
    for side, sign in (("left", 1.0), ("right", -1.0)):
        f = hand.add_body(name=f"finger_{side}", pos=[0.0, 0.0, 0.105 - PAD_HALF[2]], gravcomp=fingers.gravcomp)
        f.add_joint(
            name=f"finger_{side}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, sign, 0.0],
            range=[0.0, FINGER_MAX],
            armature=fingers.armature,
        )
        f.add_geom(
            name=f"pad_{side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(PAD_HALF),
            pos=[0.0, sign * PAD_HALF[1], 0.0],
            mass=fingers.mass,
            contype=0,
            conaffinity=0,
            rgba=[0.2, 0.2, 0.2, 1.0],
        )
        a = spec.add_actuator(name=f"finger_{side}", target=f"finger_{side}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=fingers.kp, kv=fingers.kv)
        a.ctrlrange = [0.0, FINGER_MAX]
        a.forcerange = [-fingers.force, fingers.force]
        spec.add_pair(
            name=f"pad_{side}_object",
            geomname1=f"pad_{side}",
            geomname2="object",
            condim=3,
            friction=[PAD_FRICTION, PAD_FRICTION, 0.005, 0.0001, 0.0001],
        )
        if floor:
            spec.add_pair(name=f"pad_{side}_floor", geomname1=f"pad_{side}", geomname2="floor", condim=3)


def report_gripper(spec: mujoco.MjSpec) -> None:
    """The report env's gripper and cube on push's scene: its finger servos, pad-floor contacts (for the locked
    fingers' floor contact), a 0.1 kg cube, its Euler integration and arm servos."""
    spec.delete(pair(spec, "fingers_floor"))
    add_gripper(spec, REPORT_FINGERS, floor=True)
    spec.geom("object").mass = REPORT_CUBE_MASS
    to_report_euler(spec)


class PickAndPlaceEnv(FrankaEnv):
    """FrankaPickAndPlace (observation 19, action 4)."""

    task = PICK_AND_PLACE
    action_size = 4

    def __init__(self, cfg):
        super().__init__(cfg)
        m = self.mj_model
        self._finger_qadr = np.array([int(m.jnt_qposadr[m.joint(f"finger_{s}").id]) for s in ("left", "right")])
        self._finger_act = np.array([int(m.actuator(f"finger_{s}").id) for s in ("left", "right")])
        self._finger_vadr = np.array([int(m.jnt_dofadr[m.joint(f"finger_{s}").id]) for s in ("left", "right")])

    def edit_spec(self, spec: mujoco.MjSpec) -> None:
        if self.dynamics.name == "report":
            report_gripper(spec)
        else:
            add_gripper(spec)

    def data_at(self, arm_qpos, arm_qvel, object_qpos, object_qvel, target, fingers=None):
        """``FrankaEnv.data_at``, and where given ``fingers`` = (qpos (2,), qvel (2,), ctrl (2,)) of the two fingers."""
        data = super().data_at(arm_qpos, arm_qvel, object_qpos, object_qvel, target)
        if fingers is None:
            return data
        qpos, qvel, ctrl = fingers
        return data.replace(
            qpos=data.qpos.at[self._finger_qadr].set(qpos),
            qvel=data.qvel.at[self._finger_vadr].set(qvel),
            ctrl=data.ctrl.at[self._finger_act].set(ctrl),
        )

    def finger_width(self, data) -> jax.Array:
        """Gap between the two finger pads, m."""
        return jnp.sum(data.qpos[self._finger_qadr])

    def robot_obs(self, data) -> list:
        return super().robot_obs(data) + [self.finger_width(data)[None]]

    def sample_goal(self, key: jax.Array) -> jax.Array:
        """(3,) goal: uniform in the box; a share 1 - GOAL_SURFACE_PROB lifted by U(0, GOAL_Z_MAX)."""
        k_xy, k_air, k_z = jax.random.split(key, 3)
        goal = super().sample_goal(k_xy)
        air = jax.random.uniform(k_air) >= GOAL_SURFACE_PROB
        return goal.at[2].add(jnp.where(air, jax.random.uniform(k_z, minval=0.0, maxval=GOAL_Z_MAX), 0.0))

    def set_controls(self, data, prev_data, action: jax.Array):
        """panda-gym's rule: target width = measured width + 0.2 m * action[3], within the finger range."""
        width = jnp.clip(self.finger_width(prev_data) + FINGER_WIDTH_STEP * action[3], 0.0, 2 * FINGER_MAX)
        return data.replace(ctrl=data.ctrl.at[self._finger_act].set(0.5 * width))
