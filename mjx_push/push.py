"""FrankaPush, FrankaSlide and FrankaPickAndPlace on MJX: one mocap-driven Panda, one env class.

Task semantics follow the report's env ``FrankaPushSparse-v0``; the physics choices (dynamics,
timestep, substeps, weld, fingers) and their measurements against that env's own transitions
are in docs/ENV.md. The three tasks share ``FrankaEnv``: a small ``TaskSpec`` says what the
object is, where objects and goals are sampled and whether the gripper is active, and
``build_spec`` derives each task's model from ``assets/push.xml`` by editing its ``MjSpec``.
Two dynamics (``Dynamics``): ``report`` (push's default) reproduces the report env's per-step
physics; ``fast`` is a gravity-compensated arm with 4 x 0.01 s per control step (slide's and
pick-and-place's default).
"""

from __future__ import annotations

import dataclasses
import os

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_push.quiet_mjx import import_mjx_quietly

import_mjx_quietly()
from mujoco import mjx  # noqa: E402

from mjx_push.config import EnvConfig
from mjx_push.goals import compute_reward, goal_distance, is_success
from mjx_push.types import EnvState

ASSETS = os.path.join(os.path.dirname(__file__), "assets")
XML_PATH = os.path.join(ASSETS, "push.xml")

NEUTRAL_QPOS = np.array([0.0, 0.41, 0.0, -1.85, 0.0, 2.26, 0.79])  # arm joints, rad
DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])  # hand z axis pointing down, hand x along world x
OBJECT_HALF_SIZE = 0.02  # m (push / pick-and-place cube)
OBJECT_Z = OBJECT_HALF_SIZE  # resting cube-centre height, m
XY_LOW = np.array([0.45, -0.15])  # object / goal sampling box, m
XY_HIGH = np.array([0.75, 0.15])
TARGET_Z_MIN = 0.0  # m, as the report env: mocap target z >= 0
SETTLE_TIME = 2.0  # s of MuJoCo C simulation that settles the fast-dynamics arm onto the weld at construction

# Gripper (pick-and-place): two slide fingers, each 0 (closed) .. FINGER_MAX (open), m.
FINGER_MAX = 0.04  # per finger, m; the finger width (gap between the pads) is 0 .. 2 * FINGER_MAX
FINGER_WIDTH_STEP = 0.2  # m of target-width change per unit action (panda-gym's rule)
# The fingers must not yield to the contact solver: when the hand jerks a grasped cube, the solver
# raises the pads' normal forces to get the friction it needs, and a light (0.12 kg), weakly driven
# finger (kp 1000, 40 N) was flung open within one substep and the cube fell (docs/ENV.md). A 5 kg
# finger inertia (armature) with a stiff actuator holds: omega dt = sqrt(kp / 5) * 0.01 = 0.45 and
# damping ratio ~0.9 (kv dt / m = 0.8 < 2), stable with explicit Euler; it closes in 2-3 control steps.
FINGER_KP = 10000.0  # N/m position gain of each finger (closed on the 4 cm cube: ~0.016 m short of target 0, ~160 N)
FINGER_KV = 400.0  # N s/m velocity gain
FINGER_FORCE = 300.0  # N, actuator force limit per finger
FINGER_MASS = 0.02  # kg
FINGER_ARMATURE = 5.0  # kg, the slide joints' armature (reflected inertia of the finger drive)
PAD_SHAPE = "box"  # finger pads: "box" | "capsule"
PAD_HALF = (0.01, 0.005, 0.015)  # box pad half-sizes (along x, across the grip, z), m
PAD_RADIUS = 0.01  # m, capsule pads
PAD_HALF_LENGTH = 0.01  # m, capsule pads
PAD_FRICTION = 1.0


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """What differs between the Franka tasks; everything else (arm, weld, step, reward) is shared."""

    name: str
    object_type: str  # MuJoCo geom type of the object: "box" | "cylinder"
    object_size: tuple  # MuJoCo geom size of the object, m
    object_z: float  # resting object-centre height, m
    floor_friction: float  # object-floor pair sliding friction
    finger_friction: float  # locked-finger / hand - object pairs' sliding friction
    goal_xy_low: tuple  # goal sampling box, m
    goal_xy_high: tuple
    goal_z_max: float = 0.0  # air goals: centre height object_z + U(0, goal_z_max), m
    goal_surface_prob: float = 1.0  # fraction of goals on the surface
    gripper: bool = False  # two actuated fingers and a 4th action entry (else one locked finger capsule)
    elliptic_cone: bool = False  # elliptic friction cone (a sliding object's friction opposes its velocity)
    reach_r_max: float | None = None  # mocap target kept within this horizontal distance of the base, m
    reach_z_max: float = 1.0  # and at most this high, m (only with reach_r_max)
    weld_damping: float = 0.6  # fast dynamics: damping ratio of the ee weld's solref (time constant 2 x timestep)
    dynamics: str = "report"  # the task's default dynamics (EnvConfig.dynamics overrides it)


@dataclasses.dataclass(frozen=True)
class Dynamics:
    """Physics of the arm and contacts; ``timestep`` and ``n_substeps`` are defaults EnvConfig may override."""

    name: str
    timestep: float  # s
    n_substeps: int  # physics steps per control step


# report: the report env's actuation (joint servos + mocap weld, implicitfast) over 0.32 s per step
REPORT = Dynamics("report", timestep=0.008, n_substeps=40)
# fast: gravity-compensated arm held by the weld alone, explicit Euler, 0.04 s per step
FAST = Dynamics("fast", timestep=0.01, n_substeps=4)
DYNAMICS = {d.name: d for d in (REPORT, FAST)}


PUSH = TaskSpec("push", "box", (OBJECT_HALF_SIZE,) * 3, OBJECT_Z, 1.0, 1.0, tuple(XY_LOW), tuple(XY_HIGH))
# The arm reaches about 0.80-0.82 m horizontally (ee at z = 0-0.3 m, MuJoCo C); a mocap target
# beyond that makes the weld fight a stretched arm until the simulation blows up (docs/ENV.md).
REACH_R_MAX = 0.78  # m
REACH_Z_MAX = 0.35  # m
SLIDE = TaskSpec(
    "slide", "cylinder", (0.03, 0.03), 0.03, 0.04, 1.0, (0.85, -0.15), (1.15, 0.15),
    elliptic_cone=True, reach_r_max=REACH_R_MAX, reach_z_max=REACH_Z_MAX, dynamics="fast",
)
PICK_AND_PLACE = TaskSpec(
    "pick_and_place", "box", (OBJECT_HALF_SIZE,) * 3, OBJECT_Z, 1.0, 1.0, tuple(XY_LOW), tuple(XY_HIGH),
    goal_z_max=0.2, goal_surface_prob=0.3, gripper=True, reach_r_max=REACH_R_MAX, reach_z_max=REACH_Z_MAX,
    # less weld overshoot: 0.6's jerks (up to ~35 g in a substep) shake a held cube loose (docs/ENV.md)
    weld_damping=0.8, dynamics="fast",
)
TASK_SPECS = {t.name: t for t in (PUSH, SLIDE, PICK_AND_PLACE)}


def task_spec(task: str) -> TaskSpec:
    if task not in TASK_SPECS:
        raise ValueError(f"env.task={task!r} is not allowed for a Franka env; choose one of {tuple(TASK_SPECS)}")
    return TASK_SPECS[task]


def _pair(spec: mujoco.MjSpec, name: str):
    (p,) = [p for p in spec.pairs if p.name == name]
    return p


def resolve_dynamics(cfg: EnvConfig, task: TaskSpec) -> tuple[Dynamics, float, int]:
    """(dynamics, timestep s, substeps per control step) for ``cfg`` on ``task``: config values where set,
    else the task's dynamics and that dynamics' own timestep and substeps."""
    dyn = DYNAMICS[cfg.dynamics or task.dynamics]
    timestep = dyn.timestep if cfg.timestep is None else float(cfg.timestep)
    n_substeps = dyn.n_substeps if cfg.n_substeps is None else int(cfg.n_substeps)
    return dyn, timestep, n_substeps


def _to_fast_dynamics(spec: mujoco.MjSpec, timestep: float, weld_damping: float) -> None:
    """Edit the report-dynamics scene into the fast one: gravity-compensated arm without servos or joint
    damping, explicit Euler, a stiff site weld (time constant 2 x timestep), one locked finger capsule whose
    lowest point is the ee centre, condim-3 contacts, undamped cube."""
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    for i in range(1, 8):
        spec.body(f"link{i}").gravcomp = 1.0
        spec.joint(f"joint{i}").damping = [0.0, 0.0, 0.0]
    spec.body("hand").gravcomp = 1.0
    for act in list(spec.actuators):
        spec.delete(act)
    (weld,) = [e for e in spec.equalities if e.name == "ee_weld"]
    weld.objtype = mujoco.mjtObj.mjOBJ_SITE
    weld.name1, weld.name2 = "target", "ee"
    weld.solref = [2.0 * timestep, weld_damping]
    weld.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
    spec.delete(_pair(spec, "fingers_floor"))
    fingers = spec.geom("fingers_col")
    fingers.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    fingers.meshname = ""
    fingers.pos = [0.0, 0.0, 0.08]
    fingers.size = [0.01, 0.015, 0.0]  # radius, half-length: the segment from hand z 0.065 to 0.095
    spec.joint("object").damping = [0.0, 0.0, 0.0]
    for pair in spec.pairs:
        pair.condim = 3
        pair.solref = [max(0.02, 2.0 * timestep), 1.0]


def build_spec(task: TaskSpec, dynamics: str | None = None, timestep: float | None = None) -> mujoco.MjSpec:
    """``push.xml`` edited for ``task`` and ``dynamics`` (default: the task's): object geometry, floor
    friction, the fast dynamics' arm, and (gripper) two fingers."""
    dyn = DYNAMICS[dynamics or task.dynamics]
    timestep = dyn.timestep if timestep is None else timestep
    spec = mujoco.MjSpec.from_file(XML_PATH)
    spec.option.timestep = timestep
    if dyn.name == "fast":
        _to_fast_dynamics(spec, timestep, task.weld_damping)
    obj = spec.geom("object")
    obj.type = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}[task.object_type]
    size = list(task.object_size) + [0.0] * (3 - len(task.object_size))
    obj.size = size
    spec.body("object").pos = [0.6, 0.0, task.object_z]
    spec.body("goal").pos = [0.6, 0.1, task.object_z]
    fl = _pair(spec, "object_floor")
    fl.friction = [task.floor_friction, task.floor_friction, 0.005, 0.0001, 0.0001]
    for pair in spec.pairs:
        if pair.name != "object_floor" and pair.geomname2 == "object":
            pair.friction = [task.finger_friction, task.finger_friction, 0.005, 0.0001, 0.0001]
    if task.elliptic_cone:
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if task.gripper:
        if dyn.name != "fast":
            raise ValueError("env.dynamics='report' is not allowed for pick_and_place yet; use 'fast' or null")
        spec.delete(_pair(spec, "fingers_object"))
        spec.delete(spec.geom("fingers_col"))
        hand = spec.body("hand")
        # pads (boxes by default) whose lowest points are at the ee centre (0.105 m past the flange)
        zc = 0.105 - (PAD_HALF[2] if PAD_SHAPE == "box" else PAD_RADIUS + PAD_HALF_LENGTH)
        for side, sign in (("left", 1.0), ("right", -1.0)):
            f = hand.add_body(name=f"finger_{side}", pos=[0.0, 0.0, zc], gravcomp=1.0)
            f.add_joint(
                name=f"finger_{side}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, sign, 0.0],
                range=[0.0, FINGER_MAX], armature=FINGER_ARMATURE,
            )
            if PAD_SHAPE == "box":
                f.add_geom(
                    name=f"pad_{side}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(PAD_HALF),
                    pos=[0.0, sign * PAD_HALF[1], 0.0], mass=FINGER_MASS, contype=0, conaffinity=0,
                    rgba=[0.2, 0.2, 0.2, 1.0],
                )
            else:
                f.add_geom(
                    name=f"pad_{side}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[PAD_RADIUS, 0, 0],
                    fromto=[0.0, sign * PAD_RADIUS, -PAD_HALF_LENGTH, 0.0, sign * PAD_RADIUS, PAD_HALF_LENGTH],
                    mass=FINGER_MASS, contype=0, conaffinity=0, rgba=[0.2, 0.2, 0.2, 1.0],
                )
            a = spec.add_actuator(name=f"finger_{side}", target=f"finger_{side}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
            a.set_to_position(kp=FINGER_KP, kv=FINGER_KV)
            a.ctrlrange = [0.0, FINGER_MAX]
            a.forcerange = [-FINGER_FORCE, FINGER_FORCE]
            spec.add_pair(
                name=f"pad_{side}_object", geomname1=f"pad_{side}", geomname2="object", condim=3,
                friction=[PAD_FRICTION, PAD_FRICTION, 0.005, 0.0001, 0.0001],
            )
    return spec


def load_mj_model(cfg: EnvConfig, task: TaskSpec | None = None) -> mujoco.MjModel:
    """The physics model of ``task`` (default: ``cfg.task``, push for non-Franka tasks) with ``cfg``'s
    dynamics, timestep and solver iterations."""
    if task is None:
        task = TASK_SPECS.get(cfg.task, PUSH)
    dyn, timestep, _ = resolve_dynamics(cfg, task)
    spec = build_spec(task, dyn.name, timestep)
    spec.option.iterations = cfg.solver_iterations
    spec.option.ls_iterations = cfg.ls_iterations
    return spec.compile()


def _quat_to_mat(q: jax.Array) -> jax.Array:
    """(4,) wxyz unit quaternion -> (3, 3) rotation matrix."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return jnp.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat_to_euler(mat: jax.Array) -> jax.Array:
    """(3, 3) rotation matrix -> xyz Euler angles (Gymnasium-Robotics' ``mat2euler`` convention)."""
    cy = jnp.sqrt(mat[2, 2] ** 2 + mat[1, 2] ** 2)
    ok = cy > 1e-6
    ez = jnp.where(ok, -jnp.arctan2(mat[0, 1], mat[0, 0]), -jnp.arctan2(-mat[1, 0], mat[1, 1]))
    ey = -jnp.arctan2(-mat[0, 2], cy)
    ex = jnp.where(ok, -jnp.arctan2(mat[1, 2], mat[2, 2]), 0.0)
    return jnp.stack([ex, ey, ez])


class FrankaEnv:
    """Single-instance, pure Franka goal task (batch it with ``mjx_push.wrappers.VecEnv``).

    One code path for push, slide and pick-and-place; ``task`` (a ``TaskSpec``) says what differs.
    observation: ee pos (3), ee linvel * dt (3), [finger width (1), gripper tasks only], object pos (3),
    object xyz Euler (3), object linvel * dt (3), object angvel (world frame) * dt (3); dt = control
    period. achieved_goal = object pos (3); desired_goal = goal (3).
    action: ee displacement (3) [, finger-width change (1), gripper tasks only], in [-1, 1].
    """

    goal_size = 3

    def __init__(self, cfg: EnvConfig, task: TaskSpec | None = None):
        self.task = task if task is not None else task_spec(cfg.task)
        self.dynamics, self.timestep, self.n_substeps = resolve_dynamics(cfg, self.task)
        self.observation_size = 19 if self.task.gripper else 18
        self.action_size = 4 if self.task.gripper else 3
        self.cfg = cfg
        self.episode_length = cfg.episode_length
        self.dt = self.timestep * self.n_substeps  # control period, s

        m = load_mj_model(cfg, self.task)
        self.mj_model = m
        # ids, computed once as numpy ints
        self._ee_site = int(m.site("ee").id)
        self._ee_body = int(m.body("ee").id)
        self._hand_body = int(m.body("hand").id)
        self._obj_body = int(m.body("object").id)
        self._obj_geom = int(m.geom("object").id)
        self._goal_site = int(m.site("goal").id)
        self._target_mocap = int(m.body_mocapid[m.body("target").id])
        self._goal_mocap = int(m.body_mocapid[m.body("goal").id])
        self._goal_body = int(m.body("goal").id)
        jnt = m.joint("object")
        self._obj_qadr = int(m.jnt_qposadr[jnt.id])
        self._obj_vadr = int(m.jnt_dofadr[jnt.id])
        self._hand_root = int(m.body_rootid[self._hand_body])
        if self.task.gripper:
            self._finger_qadr = np.array([int(m.jnt_qposadr[m.joint(f"finger_{s}").id]) for s in ("left", "right")])
            self._finger_act = np.array([int(m.actuator(f"finger_{s}").id) for s in ("left", "right")])

        d = self._settled_data(m)
        self.mj_data0 = d
        self.ee0 = np.array(d.site_xpos[self._ee_site])  # neutral ee centre, m

        self.model = mjx.put_model(m, impl="jax")
        self._data0 = mjx.put_data(m, d, impl="jax")
        self._physics = jax.jit(self._physics_impl)

    # ------------------------------------------------------------------ construction
    def _settled_data(self, m: mujoco.MjModel) -> mujoco.MjData:
        """The reset template. report: the neutral pose exactly, servos aimed at it, the mocap at the
        ee frame's neutral pose (as the report env resets). fast: the neutral pose settled onto the
        straight-down weld with MuJoCo C, velocities zeroed."""
        obj0 = [0.6, 0.0, self.task.object_z, 1, 0, 0, 0]
        d = mujoco.MjData(m)
        d.qpos[:7] = NEUTRAL_QPOS
        d.qpos[self._obj_qadr : self._obj_qadr + 7] = obj0
        mujoco.mj_forward(m, d)
        d.mocap_pos[self._target_mocap] = d.site_xpos[self._ee_site]
        if self.dynamics.name == "report":
            d.ctrl[:7] = NEUTRAL_QPOS
            d.mocap_quat[self._target_mocap] = d.xquat[self._ee_body]
            mujoco.mj_forward(m, d)
            return d
        d.mocap_quat[self._target_mocap] = DOWN_QUAT
        for _ in range(int(round(SETTLE_TIME / m.opt.timestep))):
            mujoco.mj_step(m, d)
        d.qvel[:] = 0.0
        d.qpos[self._obj_qadr : self._obj_qadr + 7] = obj0
        d.time = 0.0
        mujoco.mj_forward(m, d)
        d.mocap_pos[self._target_mocap] = d.site_xpos[self._ee_site]
        mujoco.mj_forward(m, d)
        return d

    # ------------------------------------------------------------------ observation
    def _ee_linvel(self, data) -> jax.Array:
        """World linear velocity of the ee centre, from the last forward pass (cvel)."""
        cvel = data.cvel[self._hand_body]  # (6,) [angular, linear] at the root subtree com
        offset = data.site_xpos[self._ee_site] - data.subtree_com[self._hand_root]
        return cvel[3:] + jnp.cross(cvel[:3], offset)

    def finger_width(self, data) -> jax.Array:
        """Gap between the two finger pads, m (gripper tasks)."""
        return jnp.sum(data.qpos[self._finger_qadr])

    def _obs(self, data, goal: jax.Array) -> dict:
        a, v = self._obj_qadr, self._obj_vadr
        obj_pos = data.qpos[a : a + 3]
        obj_mat = _quat_to_mat(data.qpos[a + 3 : a + 7])
        obj_linvel = data.qvel[v : v + 3]  # world frame (free joint)
        obj_angvel = obj_mat @ data.qvel[v + 3 : v + 6]  # local -> world frame
        robot = [data.site_xpos[self._ee_site], self._ee_linvel(data) * self.dt]
        if self.task.gripper:
            robot.append(self.finger_width(data)[None])
        observation = jnp.concatenate(
            robot + [obj_pos, mat_to_euler(obj_mat), obj_linvel * self.dt, obj_angvel * self.dt]
        ).astype(jnp.float32)
        return {
            "observation": observation,
            "achieved_goal": obj_pos.astype(jnp.float32),
            "desired_goal": goal.astype(jnp.float32),
        }

    # ------------------------------------------------------------------ API
    def sample_goal(self, key: jax.Array) -> jax.Array:
        """(3,) goal: uniform in the task's goal box; gripper tasks lift a share of goals into the air."""
        t = self.task
        k_xy, k_air, k_z = jax.random.split(key, 3)
        xy = jax.random.uniform(k_xy, (2,), minval=jnp.asarray(t.goal_xy_low), maxval=jnp.asarray(t.goal_xy_high))
        z = jnp.float32(t.object_z)
        if t.goal_z_max > 0:
            air = jax.random.uniform(k_air) >= t.goal_surface_prob
            z = z + jnp.where(air, jax.random.uniform(k_z, minval=0.0, maxval=t.goal_z_max), 0.0)
        return jnp.concatenate([xy, jnp.reshape(z, (1,))])

    def reset(self, key: jax.Array) -> EnvState:
        """New episode: object and goal sampled per the task, arm at the settled neutral pose.

        Cheap: only the object's qpos, the goal mocap and the derived poses of those two bodies
        are written into the precomputed neutral data (no physics step).
        """
        key, k_obj, k_goal = jax.random.split(key, 3)
        lo, hi = jnp.asarray(XY_LOW), jnp.asarray(XY_HIGH)
        obj_xy = jax.random.uniform(k_obj, (2,), minval=lo, maxval=hi)
        if self.task.name == "push":  # bit-for-bit the original push sampler
            goal = jnp.concatenate([jax.random.uniform(k_goal, (2,), minval=lo, maxval=hi), jnp.array([OBJECT_Z])])
        else:
            goal = self.sample_goal(k_goal)
        obj = jnp.concatenate([obj_xy, jnp.array([self.task.object_z])])

        d0 = self._data0
        a = self._obj_qadr
        qpos = d0.qpos.at[a : a + 3].set(obj).at[a + 3 : a + 7].set(jnp.array([1.0, 0.0, 0.0, 0.0]))
        eye = jnp.eye(3).reshape(9)
        data = d0.replace(
            qpos=qpos,
            mocap_pos=d0.mocap_pos.at[self._goal_mocap].set(goal),
            xpos=d0.xpos.at[self._obj_body].set(obj).at[self._goal_body].set(goal),
            xipos=d0.xipos.at[self._obj_body].set(obj),
            xquat=d0.xquat.at[self._obj_body].set(jnp.array([1.0, 0.0, 0.0, 0.0])),
            xmat=d0.xmat.at[self._obj_body].set(eye.reshape(3, 3)),
            geom_xpos=d0.geom_xpos.at[self._obj_geom].set(obj),
            geom_xmat=d0.geom_xmat.at[self._obj_geom].set(eye.reshape(3, 3)),
            site_xpos=d0.site_xpos.at[self._goal_site].set(goal),
        )
        obs = self._obs(data, goal)
        dist = goal_distance(obs["achieved_goal"], goal)
        return EnvState(
            data=data,
            obs=obs,
            reward=jnp.float32(0.0),
            terminated=jnp.bool_(False),
            truncated=jnp.bool_(False),
            step=jnp.int32(0),
            key=key,
            info={"is_success": is_success(obs["achieved_goal"], goal, self.cfg), "nonfinite": jnp.bool_(False)},
            metrics={"distance": dist.astype(jnp.float32), "nonfinite": jnp.float32(0.0), "nonfinite_action": jnp.float32(0.0)},
        )

    def _target(self, ee: jax.Array, action: jax.Array) -> jax.Array:
        """Mocap target = ee + action_scale * action, z >= 0; non-push tasks also stay within reach."""
        target = ee + self.cfg.action_scale * action[:3]
        target = target.at[2].set(jnp.maximum(target[2], TARGET_Z_MIN))
        if self.task.reach_r_max is not None:
            r = jnp.linalg.norm(target[:2])
            target = target.at[:2].multiply(jnp.minimum(1.0, self.task.reach_r_max / jnp.maximum(r, 1e-9)))
            target = target.at[2].set(jnp.minimum(target[2], self.task.reach_z_max))
        return target

    def physics(self, data):
        """One control period of physics: ``n_substeps`` MJX steps with the data's mocap target and ctrl.

        A ``jax.jit`` made once per env: JAX traces it once per input shape and reuses that trace in
        every program that steps this env (prefill, training chunk, evaluation), instead of tracing
        MJX's step again in each of them; XLA inlines it, so the compiled code is the same."""
        return self._physics(data)

    def _physics_impl(self, data):
        model = self.model
        return jax.lax.fori_loop(0, self.n_substeps, lambda _, d: mjx.step(model, d), data)

    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        """One control step: mocap target = ee + action_scale * clip(action), n physics substeps."""
        if action.shape != (self.action_size,):
            raise ValueError(
                f"action has shape {tuple(action.shape)}; expected (action_size,) = ({self.action_size},)"
            )
        # jnp.clip(NaN) is NaN: non-finite action entries become 0 (hold still) before clipping,
        # so a NaN policy output never reaches the simulator.
        bad_action = ~jnp.all(jnp.isfinite(action))
        action = jnp.clip(jnp.where(jnp.isfinite(action), action, 0.0), -1.0, 1.0)
        goal = state.obs["desired_goal"]
        ee = state.obs["observation"][:3]
        target = self._target(ee, action)
        data = state.data.replace(mocap_pos=state.data.mocap_pos.at[self._target_mocap].set(target))
        if self.task.gripper:
            # panda-gym's rule: target width = measured width + 0.2 m * action, within the finger range
            width = jnp.clip(self.finger_width(state.data) + FINGER_WIDTH_STEP * action[3], 0.0, 2 * FINGER_MAX)
            data = data.replace(ctrl=data.ctrl.at[self._finger_act].set(0.5 * width))

        data = self.physics(data)

        finite = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.isfinite(data.qvel))
        # A physics fault keeps the previous (finite) data and ends the episode.
        data = jax.tree.map(lambda new, old: jnp.where(finite, new, old), data, state.data)
        nonfinite = ~finite

        obs = self._obs(data, goal)
        success = is_success(obs["achieved_goal"], goal, self.cfg)
        reward = jnp.where(nonfinite, 0.0, compute_reward(obs["achieved_goal"], goal, self.cfg))
        terminated = nonfinite | (success & self.cfg.terminate_on_success)
        step = state.step + 1
        truncated = (step >= self.episode_length) & ~terminated
        return state.replace(
            data=data,
            obs=obs,
            reward=reward.astype(jnp.float32),
            terminated=terminated,
            truncated=truncated,
            step=step,
            info={"is_success": success, "nonfinite": nonfinite},
            metrics={
                "distance": goal_distance(obs["achieved_goal"], goal).astype(jnp.float32),
                "nonfinite": nonfinite.astype(jnp.float32),
                "nonfinite_action": bad_action.astype(jnp.float32),
            },
        )


class PushEnv(FrankaEnv):
    """FrankaPush: push a 4 cm cube to a goal on the floor (observation 18, action 3)."""

    observation_size = 18
    action_size = 3

    def __init__(self, cfg: EnvConfig):
        super().__init__(cfg, PUSH)


class SlideEnv(FrankaEnv):
    """FrankaSlide: strike a puck on a low-friction floor to a goal beyond reach (observation 18, action 3)."""

    observation_size = 18
    action_size = 3

    def __init__(self, cfg: EnvConfig):
        super().__init__(cfg, SLIDE)


class PickAndPlaceEnv(FrankaEnv):
    """FrankaPickAndPlace: grasp the cube and carry it to a goal, maybe in the air (observation 19, action 4).

    Same 1 kg cube as push; stiff, heavy fingers and a weld damping ratio of 0.8 make the grasp hold
    through the arm's motion (docs/ENV.md, "FrankaPickAndPlace").
    """

    observation_size = 19
    action_size = 4

    def __init__(self, cfg: EnvConfig):
        super().__init__(cfg, PICK_AND_PLACE)
