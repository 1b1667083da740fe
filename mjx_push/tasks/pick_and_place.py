"""FrankaPickAndPlace: carry the cube to a goal on the floor or up to 0.2 m above it. Observation 19 (finger
width after the ee velocity), action 4 (finger width); two actuated slide fingers; fast dynamics only."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_push.tasks.franka import XY_HIGH, XY_LOW, FrankaEnv
from mjx_push.tasks.scene import CUBE_HALF_SIZE, REACH_R_MAX, REACH_Z_MAX, TaskSpec, pair

PICK_AND_PLACE = TaskSpec(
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
GOAL_Z_MAX = 0.2  # air goals: centre height CUBE_HALF_SIZE + U(0, GOAL_Z_MAX), m
GOAL_SURFACE_PROB = 0.3  # share of goals on the surface
FINGER_MAX = 0.04  # per finger, m: the finger width (gap between the pads) is 0 .. 2 * FINGER_MAX
FINGER_WIDTH_STEP = 0.2  # m of target-width change per unit action (panda-gym's rule)
# stiff, heavy fingers that do not yield under a jerked cube (docs/ENV.md): omega dt 0.45, damping ratio ~0.9
FINGER_KP = 10000.0  # N/m position gain of each finger
FINGER_KV = 400.0  # N s/m velocity gain
FINGER_FORCE = 300.0  # N, actuator force limit per finger
FINGER_MASS = 0.02  # kg
FINGER_ARMATURE = 5.0  # kg, the slide joints' armature (reflected inertia of the finger drive)
PAD_HALF = (0.01, 0.005, 0.015)  # box pad half-sizes (along x, across the grip, z), m
PAD_FRICTION = 1.0


def add_gripper(spec: mujoco.MjSpec) -> None:
    """Two slide fingers for the locked hull, box pads ending at the ee centre, each with an actuator and contact."""
    spec.delete(pair(spec, "fingers_object"))
    spec.delete(spec.geom("fingers_col"))
    hand = spec.body("hand")
    for side, sign in (("left", 1.0), ("right", -1.0)):
        f = hand.add_body(name=f"finger_{side}", pos=[0.0, 0.0, 0.105 - PAD_HALF[2]], gravcomp=1.0)
        f.add_joint(
            name=f"finger_{side}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, sign, 0.0],
            range=[0.0, FINGER_MAX],
            armature=FINGER_ARMATURE,
        )
        f.add_geom(
            name=f"pad_{side}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(PAD_HALF),
            pos=[0.0, sign * PAD_HALF[1], 0.0],
            mass=FINGER_MASS,
            contype=0,
            conaffinity=0,
            rgba=[0.2, 0.2, 0.2, 1.0],
        )
        a = spec.add_actuator(name=f"finger_{side}", target=f"finger_{side}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_position(kp=FINGER_KP, kv=FINGER_KV)
        a.ctrlrange = [0.0, FINGER_MAX]
        a.forcerange = [-FINGER_FORCE, FINGER_FORCE]
        spec.add_pair(
            name=f"pad_{side}_object",
            geomname1=f"pad_{side}",
            geomname2="object",
            condim=3,
            friction=[PAD_FRICTION, PAD_FRICTION, 0.005, 0.0001, 0.0001],
        )


class PickAndPlaceEnv(FrankaEnv):
    """FrankaPickAndPlace (observation 19, action 4)."""

    task = PICK_AND_PLACE
    action_size = 4

    def __init__(self, cfg):
        if (cfg.dynamics or self.task.dynamics) != "fast":
            raise ValueError("env.dynamics='report' is not allowed for pick_and_place; use 'fast' or null")
        super().__init__(cfg)
        m = self.mj_model
        self._finger_qadr = np.array([int(m.jnt_qposadr[m.joint(f"finger_{s}").id]) for s in ("left", "right")])
        self._finger_act = np.array([int(m.actuator(f"finger_{s}").id) for s in ("left", "right")])
        self._finger_vadr = np.array([int(m.jnt_dofadr[m.joint(f"finger_{s}").id]) for s in ("left", "right")])

    def edit_spec(self, spec: mujoco.MjSpec) -> None:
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
