"""The Franka scene: ``assets/push.xml`` edited through its ``MjSpec`` for a ``TaskSpec`` and a ``Dynamics``."""

from __future__ import annotations

import dataclasses
import os
from typing import TYPE_CHECKING, Callable, Optional

import mujoco

if TYPE_CHECKING:
    from mjx_push.config import EnvConfig

XML_PATH = os.path.join(os.path.dirname(os.path.dirname(__file__)), "assets", "push.xml")
REACH_R_MAX = 0.78  # m, within the arm's reach: a target beyond makes the weld blow the simulation up (docs/ENV.md)
CUBE_HALF_SIZE = 0.02  # m, the push and pick-and-place cube
REACH_Z_MAX = 0.35  # m


@dataclasses.dataclass(frozen=True, kw_only=True)
class TaskSpec:
    """The numbers that tell the Franka tasks apart (keywords only)."""

    name: str
    object_type: str  # MuJoCo geom type of the object: "box" | "cylinder"
    object_size: tuple  # MuJoCo geom size of the object, m
    object_z: float  # resting object-centre height, m
    floor_friction: float  # object-floor sliding friction
    finger_friction: float  # fingers / hand - object sliding friction
    goal_xy_low: tuple  # goal sampling box, m
    goal_xy_high: tuple
    elliptic_cone: bool = False  # elliptic friction cone (a sliding object's friction opposes its velocity)
    reach_r_max: float | None = None  # mocap target kept within this horizontal distance of the base, m
    reach_z_max: float = 1.0  # and at most this high, m (only with reach_r_max)
    weld_damping: float = 0.6  # fast dynamics: damping ratio of the ee weld (time constant 2 x timestep)
    dynamics: str = "report"  # the task's default dynamics (EnvConfig.dynamics overrides it)
    report_step: tuple | None = None  # (timestep s, physics steps per control step) on the report dynamics
    fast: TaskSpec | None = None  # the task as the fast dynamics has it, where it differs (reach guard, cone)

    def on(self, dynamics: str) -> TaskSpec:
        """The spec of this task on ``dynamics`` (report | fast)."""
        return self.fast if dynamics == "fast" and self.fast is not None else self


@dataclasses.dataclass(frozen=True)
class Dynamics:
    """Physics of the arm and contacts; EnvConfig may override ``timestep`` and ``n_substeps``."""

    name: str
    timestep: float  # s
    n_substeps: int  # physics steps per control step


REPORT = Dynamics("report", timestep=0.008, n_substeps=40)  # servo-held arm + weld, implicitfast, 0.32 s
FAST = Dynamics("fast", timestep=0.01, n_substeps=4)  # gravity-compensated arm, explicit Euler, 0.04 s
DYNAMICS = {d.name: d for d in (REPORT, FAST)}


def resolve_dynamics(cfg: EnvConfig, task: TaskSpec) -> tuple[Dynamics, float, int]:
    """(dynamics, timestep s, substeps per control step): ``cfg``'s values where set, else the task's own step on
    the report dynamics where it has one, else the dynamics'."""
    dyn = DYNAMICS[cfg.dynamics or task.dynamics]
    own = task.report_step if dyn is REPORT and task.report_step is not None else (dyn.timestep, dyn.n_substeps)
    timestep = own[0] if cfg.timestep is None else float(cfg.timestep)
    n_substeps = own[1] if cfg.n_substeps is None else int(cfg.n_substeps)
    return dyn, timestep, n_substeps


def pair(spec: mujoco.MjSpec, name: str):
    (p,) = [p for p in spec.pairs if p.name == name]
    return p


def to_report_euler(spec: mujoco.MjSpec) -> None:
    """The report arm as the report env's slide and pick-and-place step it: Euler integration, each servo's velocity
    gain (kp / 10) in its actuator and the joints' own damping of 1 (push keeps the gain in the joints' damping under
    implicitfast, docs/ENV.md)."""
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    for i in range(1, 8):
        a = spec.actuator(f"joint{i}")
        a.set_to_position(kp=a.gainprm[0], kv=a.gainprm[0] / 10.0)
        spec.joint(f"joint{i}").damping = [1.0, 0.0, 0.0]


def to_fast_dynamics(spec: mujoco.MjSpec, timestep: float, weld_damping: float) -> None:
    """The report scene made the fast one: gravity-compensated arm without servos or joint damping, explicit
    Euler, a stiff site weld, one finger capsule ending at the ee centre, condim-3 contacts, undamped object."""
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
    spec.delete(pair(spec, "fingers_floor"))
    fingers = spec.geom("fingers_col")
    fingers.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    fingers.meshname = ""
    fingers.pos = [0.0, 0.0, 0.08]
    fingers.size = [0.01, 0.015, 0.0]  # radius, half-length: hand z 0.065 to 0.095
    spec.joint("object").damping = [0.0, 0.0, 0.0]
    for p in spec.pairs:
        p.condim = 3
        p.solref = [max(0.02, 2.0 * timestep), 1.0]


def build_model(
    cfg: EnvConfig, task: TaskSpec, edit: Optional[Callable[[mujoco.MjSpec], None]] = None
) -> mujoco.MjModel:
    """``task``'s model with ``cfg``'s dynamics, timestep and solver iterations; ``edit`` (a task's own) runs last."""
    return build_spec(cfg, task, edit).compile()


def build_spec(cfg: EnvConfig, task: TaskSpec, edit: Optional[Callable[[mujoco.MjSpec], None]] = None) -> mujoco.MjSpec:
    """The ``MjSpec`` that ``build_model`` compiles (the renderer dresses its own copy)."""
    dyn, timestep, _ = resolve_dynamics(cfg, task)
    task = task.on(dyn.name)
    spec = mujoco.MjSpec.from_file(XML_PATH)
    spec.option.timestep = timestep
    spec.option.iterations = cfg.solver_iterations
    spec.option.ls_iterations = cfg.ls_iterations
    if dyn.name == "fast":
        to_fast_dynamics(spec, timestep, task.weld_damping)
    obj = spec.geom("object")
    obj.type = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}[task.object_type]
    obj.size = list(task.object_size) + [0.0] * (3 - len(task.object_size))
    spec.body("object").pos = [0.6, 0.0, task.object_z]
    spec.body("goal").pos = [0.6, 0.1, task.object_z]
    pair(spec, "object_floor").friction = [task.floor_friction, task.floor_friction, 0.005, 0.0001, 0.0001]
    for p in spec.pairs:
        if p.name != "object_floor" and p.geomname2 == "object":
            p.friction = [task.finger_friction, task.finger_friction, 0.005, 0.0001, 0.0001]
    if task.elliptic_cone:
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    if edit is not None:
        edit(spec)
    return spec
