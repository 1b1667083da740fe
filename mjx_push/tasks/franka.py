"""``FrankaEnv``, the mocap-driven Panda every Franka task shares: scene, physics (MJX or MuJoCo C), observation,
reset, step, non-finite guard; a task is a ``TaskSpec`` and a subclass of what differs (docs/ENV.md)."""

from __future__ import annotations

import copy
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_push.config import EnvConfig
from mjx_push.goals import GoalTask, goal_distance
from mjx_push.physics import make_engine, resolve_backend
from mjx_push.physics.contract import Current
from mjx_push.physics.quiet import mjx
from mjx_push.tasks.scene import TaskSpec, build_spec, resolve_dynamics
from mjx_push.types import EnvState

NEUTRAL_QPOS = np.array([0.0, 0.41, 0.0, -1.85, 0.0, 2.26, 0.79])  # arm joints, rad
DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])  # hand z axis down, hand x along world x
XY_LOW = np.array([0.45, -0.15])  # object sampling box (push: also the goal box), m
XY_HIGH = np.array([0.75, 0.15])
TARGET_Z_MIN = 0.0  # m, as the report env: mocap target z >= 0
SETTLE_TIME = 2.0  # s of MuJoCo C that settles the fast-dynamics arm onto its weld


def quat_to_mat(q: jax.Array) -> jax.Array:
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


class FrankaEnv(GoalTask):
    """Single-instance, pure Franka goal task (batch it with ``mjx_push.wrappers.VecEnv``). observation: ee pos
    (3), ee linvel * dt (3), [task extras, ``robot_obs``], object pos (3), object xyz Euler (3), object linvel *
    dt (3), object angvel (world frame) * dt (3); dt = control period. achieved_goal = object pos (3);
    desired_goal = goal (3). action: ee displacement (3) in [-1, 1], then the task's extra entries."""

    task: TaskSpec
    action_size = 3  # ee displacement; a task with more actuators adds entries
    goal_size = 3

    def __init__(self, cfg: EnvConfig):
        self.cfg = cfg
        self.dynamics, self.timestep, self.n_substeps = resolve_dynamics(cfg, self.task)
        self.task = self.task.on(self.dynamics.name)
        self.episode_length = cfg.episode_length
        self.dt = self.timestep * self.n_substeps  # control period, s
        m = self.load_model()
        self.mj_model = m  # the task's model: MuJoCo C steps it, the renderer draws it
        self.mjx_model = self.load_mjx_model()  # the MJX engines' (JAX, Warp): the task's or its stand-in
        self._ee_site = int(m.site("ee").id)
        self._ee_body = int(m.body("ee").id)
        self._hand_body = int(m.body("hand").id)
        self._hand_root = int(m.body_rootid[self._hand_body])
        self._obj_body = int(m.body("object").id)
        self._obj_geom = int(m.geom("object").id)
        self._goal_body = int(m.body("goal").id)
        self._goal_site = int(m.site("goal").id)
        self._target_mocap = int(m.body_mocapid[m.body("target").id])
        self._goal_mocap = int(m.body_mocapid[self._goal_body])
        self._obj_qadr = int(m.jnt_qposadr[m.joint("object").id])
        self._obj_vadr = int(m.jnt_dofadr[m.joint("object").id])
        d = self._settled_data(m)
        self.mj_data0 = d
        self.ee0 = np.array(d.site_xpos[self._ee_site])  # neutral ee centre, m
        mx = self.mjx_model
        # the reset template, in the JAX layout of the MJX engines' model that every engine takes
        self._data0 = mjx.put_data(mx, d if mx is m else self._settled_data(mx), impl="jax")
        self.backend = resolve_backend(cfg.backend)
        self._engine = make_engine(self.backend, self.engine_model, self.n_substeps)

    @functools.cached_property
    def observation_size(self) -> int:
        """Entries of ``obs["observation"]``: the robot's (``robot_obs``) and the object's 12."""
        goal = jax.ShapeDtypeStruct((self.goal_size,), jnp.float32)
        return int(jax.eval_shape(self._obs, self._data0, goal)["observation"].shape[0])

    def load_model(self) -> mujoco.MjModel:
        return self.spec().compile()

    def load_mjx_model(self) -> mujoco.MjModel:
        """The model MJX's engines (JAX, Warp) step: the task's, or where it has a contact MJX's JAX implementation
        cannot collide, the stand-in ``mjx_stand_in`` makes of it (same bodies, joints and geoms: one Data layout)."""
        spec = self.spec()
        return spec.compile() if self.mjx_stand_in(spec) else self.mj_model

    def mjx_stand_in(self, spec: mujoco.MjSpec) -> bool:
        """Edit ``spec`` into the MJX engines' stand-in for the task's model; False where none is needed."""
        return False

    @property
    def engine_model(self) -> mujoco.MjModel:
        """The model ``env.backend``'s engine steps: the task's on MuJoCo C, ``mjx_model`` on MJX's engines."""
        return self.mj_model if self.backend == "mujoco" else self.mjx_model

    def spec(self) -> mujoco.MjSpec:
        """A fresh ``MjSpec`` of this env's model (``mjx_push.render`` dresses one for the camera)."""
        return build_spec(self.cfg, self.task, self.edit_spec)

    def edit_spec(self, spec: mujoco.MjSpec) -> None:
        """A task's own scene edits (none here)."""

    def _settled_data(self, m: mujoco.MjModel) -> mujoco.MjData:
        """The reset template. report: the neutral pose, servos and mocap aimed at it (as the report env resets).
        fast: the neutral pose settled onto the straight-down weld with MuJoCo C, velocities zeroed."""
        obj0 = [0.6, 0.0, self.task.object_z, 1, 0, 0, 0]
        a = self._obj_qadr
        d = mujoco.MjData(m)
        d.qpos[:7] = NEUTRAL_QPOS
        d.qpos[a : a + 7] = obj0
        mujoco.mj_forward(m, d)
        d.mocap_pos[self._target_mocap] = d.site_xpos[self._ee_site]
        if self.dynamics.name == "report":
            d.ctrl[:7] = NEUTRAL_QPOS
            d.mocap_quat[self._target_mocap] = d.xquat[self._ee_body]
        else:
            d.mocap_quat[self._target_mocap] = DOWN_QUAT
            mujoco.mj_step(m, d, nstep=int(round(SETTLE_TIME / m.opt.timestep)))
            d.qvel[:] = 0.0
            d.qpos[a : a + 7] = obj0
            d.time = 0.0
            mujoco.mj_forward(m, d)
            d.mocap_pos[self._target_mocap] = d.site_xpos[self._ee_site]
        mujoco.mj_forward(m, d)
        return d

    def with_engine(self, model: mujoco.MjModel | None = None, **options) -> FrankaEnv:
        """This env with its engine rebuilt on ``model`` (default ``engine_model``; one of this env's Data layout)
        with ``options`` (e.g. the Warp engine's ``graph_mode``)."""
        env = copy.copy(self)
        env._engine = make_engine(self.backend, model or self.engine_model, self.n_substeps, **options)
        return env

    def data_at(self, arm_qpos, arm_qvel, object_qpos, object_qvel, target):
        """The reset template with the arm's 7 joint positions and velocities, the object's free joint (7 qpos, 6
        qvel) and the mocap target (3) set: a state to step from (``physics``), one env's Data."""
        d0, a, v = self._data0, self._obj_qadr, self._obj_vadr
        qpos = d0.qpos.at[:7].set(arm_qpos).at[a : a + 7].set(object_qpos)
        qvel = d0.qvel.at[:7].set(arm_qvel).at[v : v + 6].set(object_qvel)
        return self.set_target(d0.replace(qpos=qpos, qvel=qvel), target)

    def set_target(self, data, target):
        """``data`` with the mocap target the ee follows at ``target`` (3,), m."""
        return data.replace(mocap_pos=data.mocap_pos.at[self._target_mocap].set(target))

    def ee_pos(self, data) -> jax.Array:
        """(3,) the ee centre of one env's Data, m."""
        return Current(data).site_xpos[self._ee_site]

    def object_state(self, data) -> tuple:
        """(pos (3), wxyz quat (4), linvel (3), angvel (3, local frame)) of one env's object, from its free joint."""
        data, a, v = Current(data), self._obj_qadr, self._obj_vadr
        return data.qpos[a : a + 3], data.qpos[a + 3 : a + 7], data.qvel[v : v + 3], data.qvel[v + 3 : v + 6]

    def render_state(self, data):
        """The physics qpos a frame is drawn from (``mjx_push.render.render_model``)."""
        return data.qpos

    def physics(self, data):
        """One control period, ``n_substeps`` physics steps; one ``jax.jit`` per env, so programs share one trace."""
        return self._engine(data)[0]

    def physics_overflow(self, data):
        """(``physics(data)``, overflow): overflow is True where the engine could not hold the step's contacts or
        constraints (the Warp engine's capacity; never for the others), so the step is not the model's physics."""
        return self._engine(data)

    def _ee_linvel(self, data) -> jax.Array:
        """World linear velocity of the ee centre, from the last forward pass (cvel)."""
        cvel = data.cvel[self._hand_body]  # (6,) [angular, linear] at the root subtree com
        offset = data.site_xpos[self._ee_site] - data.subtree_com[self._hand_root]
        return cvel[3:] + jnp.cross(cvel[:3], offset)

    def robot_obs(self, data) -> list:
        """The robot's part of the observation: ee position (3) and ee linear velocity * dt (3)."""
        return [data.site_xpos[self._ee_site], self._ee_linvel(data) * self.dt]

    def _obs(self, data, goal: jax.Array) -> dict:
        data = Current(data)  # the fields every engine keeps current, and no other
        obj_pos, obj_quat, obj_linvel, obj_angvel = self.object_state(data)  # linvel in the world frame (free joint)
        obj_mat = quat_to_mat(obj_quat)
        obj_angvel = obj_mat @ obj_angvel  # local -> world frame
        observation = jnp.concatenate(
            self.robot_obs(data) + [obj_pos, mat_to_euler(obj_mat), obj_linvel * self.dt, obj_angvel * self.dt]
        ).astype(jnp.float32)
        return {
            "observation": observation,
            "achieved_goal": obj_pos.astype(jnp.float32),
            "desired_goal": goal.astype(jnp.float32),
        }

    def sample_goal(self, key: jax.Array) -> jax.Array:
        """(3,) goal: uniform in the task's goal box, on the surface."""
        t = self.task
        xy = jax.random.uniform(key, (2,), minval=jnp.asarray(t.goal_xy_low), maxval=jnp.asarray(t.goal_xy_high))
        return jnp.concatenate([xy, jnp.array([t.object_z])])

    def reset(self, key: jax.Array) -> EnvState:
        """New episode: object and goal sampled into the neutral data (no physics step)."""
        key, k_obj, k_goal = jax.random.split(key, 3)
        obj = jnp.concatenate(
            [jax.random.uniform(k_obj, (2,), minval=XY_LOW, maxval=XY_HIGH), jnp.array([self.task.object_z])]
        )
        goal = self.sample_goal(k_goal)
        d0, a = self._data0, self._obj_qadr
        unit_quat, eye = jnp.array([1.0, 0.0, 0.0, 0.0]), jnp.eye(3)
        data = d0.replace(
            qpos=d0.qpos.at[a : a + 3].set(obj).at[a + 3 : a + 7].set(unit_quat),
            mocap_pos=d0.mocap_pos.at[self._goal_mocap].set(goal),
            xpos=d0.xpos.at[self._obj_body].set(obj).at[self._goal_body].set(goal),
            xipos=d0.xipos.at[self._obj_body].set(obj),
            xquat=d0.xquat.at[self._obj_body].set(unit_quat),
            xmat=d0.xmat.at[self._obj_body].set(eye),
            geom_xpos=d0.geom_xpos.at[self._obj_geom].set(obj),
            geom_xmat=d0.geom_xmat.at[self._obj_geom].set(eye),
            site_xpos=d0.site_xpos.at[self._goal_site].set(goal),
        )
        obs = self._obs(data, goal)
        return EnvState(
            data=data,
            obs=obs,
            reward=jnp.float32(0.0),
            terminated=jnp.bool_(False),
            truncated=jnp.bool_(False),
            step=jnp.int32(0),
            key=key,
            info={"is_success": self.is_success(obs["achieved_goal"], goal), "nonfinite": jnp.bool_(False)},
            metrics={
                "distance": goal_distance(obs["achieved_goal"], goal).astype(jnp.float32),
                "nonfinite": jnp.float32(0.0),
                "nonfinite_action": jnp.float32(0.0),
                "physics_overflow": jnp.float32(0.0),
            },
        )

    def _target(self, ee: jax.Array, action: jax.Array) -> jax.Array:
        """Mocap target = ee + action_scale * action, z >= 0, within the task's reach if it has one."""
        target = ee + self.cfg.action_scale * action[:3]
        target = target.at[2].set(jnp.maximum(target[2], TARGET_Z_MIN))
        if self.task.reach_r_max is not None:
            r = jnp.linalg.norm(target[:2])
            target = target.at[:2].multiply(jnp.minimum(1.0, self.task.reach_r_max / jnp.maximum(r, 1e-9)))
            target = target.at[2].set(jnp.minimum(target[2], self.task.reach_z_max))
        return target

    def set_controls(self, data, prev_data, action: jax.Array):
        """A task's actuator commands from its extra action entries (none here); ``prev_data``: the last step's
        Data as a ``Current`` view."""
        return data

    def step(self, state: EnvState, action: jax.Array) -> EnvState:
        """One control step: mocap target = ee + action_scale * clip(action), then the physics."""
        if action.shape != (self.action_size,):
            raise ValueError(f"action has shape {tuple(action.shape)}; expected (action_size,) = ({self.action_size},)")
        # jnp.clip(NaN) is NaN: non-finite entries become 0 (hold still), so NaN never reaches the simulator
        bad_action = ~jnp.all(jnp.isfinite(action))
        action = jnp.clip(jnp.where(jnp.isfinite(action), action, 0.0), -1.0, 1.0)
        goal = state.obs["desired_goal"]
        target = self._target(state.obs["observation"][:3], action)
        data = self.set_target(state.data, target)
        data, overflow = self.physics_overflow(self.set_controls(data, Current(state.data), action))
        # a physics fault (non-finite state, or an engine out of capacity) keeps the previous data and ends the episode
        finite = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.isfinite(data.qvel)) & ~overflow
        data = jax.tree.map(lambda new, old: jnp.where(finite, new, old), data, state.data)
        obs = self._obs(data, goal)
        success = self.is_success(obs["achieved_goal"], goal)
        reward = jnp.where(finite, self.compute_reward(obs["achieved_goal"], goal), 0.0)
        terminated = ~finite | (success & self.cfg.terminate_on_success)
        step = state.step + 1
        return state.replace(
            data=data,
            obs=obs,
            reward=reward.astype(jnp.float32),
            terminated=terminated,
            truncated=(step >= self.episode_length) & ~terminated,
            step=step,
            info={"is_success": success, "nonfinite": ~finite},
            metrics={
                "distance": goal_distance(obs["achieved_goal"], goal).astype(jnp.float32),
                "nonfinite": (~finite).astype(jnp.float32),
                "nonfinite_action": bad_action.astype(jnp.float32),
                "physics_overflow": overflow.astype(jnp.float32),
            },
        )
