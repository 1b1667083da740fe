"""FrankaPush on MJX: push a 4 cm cube to a goal on the floor with a mocap-driven Panda.

Task semantics follow DESIGN.md section 1 (the source's ``FrankaPushSparse-v0``); the
physics choices (timestep, substeps, weld) and their measurements are in docs/ENV.md.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx


from mjx_push.config import EnvConfig
from mjx_push.goals import compute_reward, goal_distance, is_success
from mjx_push.types import EnvState

ASSETS = os.path.join(os.path.dirname(__file__), "assets")
XML_PATH = os.path.join(ASSETS, "push.xml")

NEUTRAL_QPOS = np.array([0.0, 0.41, 0.0, -1.85, 0.0, 2.26, 0.79])  # arm joints, rad
DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])  # hand z axis pointing down, hand x along world x
OBJECT_HALF_SIZE = 0.02  # m
OBJECT_Z = OBJECT_HALF_SIZE  # resting cube-centre height, m
XY_LOW = np.array([0.45, -0.15])  # object / goal sampling box, m
XY_HIGH = np.array([0.75, 0.15])
TARGET_Z_MIN = 0.0  # m; the fingers' lowest point is the ee centre, so z >= 0 keeps them on the floor
SETTLE_TIME = 2.0  # s of MuJoCo C simulation that settles the arm onto the weld at construction


def load_mj_model(cfg: EnvConfig) -> mujoco.MjModel:
    """The physics model with ``cfg``'s timestep, solver iterations and weld time constant."""
    spec = mujoco.MjSpec.from_file(XML_PATH)
    spec.option.timestep = cfg.timestep
    spec.option.iterations = cfg.solver_iterations
    spec.option.ls_iterations = cfg.ls_iterations
    (weld,) = [e for e in spec.equalities if e.name == "ee_weld"]
    weld.solref = [2.0 * cfg.timestep, 0.6]  # MuJoCo's stiffest safe time constant
    for pair in spec.pairs:
        pair.solref = [max(0.02, 2.0 * cfg.timestep), 1.0]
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


class PushEnv:
    """Single-instance, pure FrankaPush env (batch it with ``mjx_push.wrappers.VecEnv``).

    observation (18,): ee pos (3), ee linvel * dt (3), object pos (3), object xyz Euler (3),
    object linvel * dt (3), object angvel (world frame) * dt (3); dt = control period.
    achieved_goal = object pos (3); desired_goal = goal (3).
    """

    observation_size = 18
    goal_size = 3
    action_size = 3

    def __init__(self, cfg: EnvConfig):
        self.cfg = cfg
        self.episode_length = cfg.episode_length
        self.n_substeps = cfg.n_substeps
        self.dt = cfg.timestep * cfg.n_substeps  # control period, s

        m = load_mj_model(cfg)
        self.mj_model = m
        # ids, computed once as numpy ints
        self._ee_site = int(m.site("ee").id)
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

        d = self._settled_data(m)
        self.mj_data0 = d
        self.ee0 = np.array(d.site_xpos[self._ee_site])  # neutral ee centre, m

        impl = cfg.impl
        if impl == "warp":
            try:
                import warp  # noqa: F401
            except ImportError as e:
                raise ValueError(
                    "env.impl='warp' is not allowed here; it needs the warp-lang package "
                    "(pip install warp-lang) and an NVIDIA GPU"
                ) from e
            self.model = mjx.put_model(m, impl="warp")
            self._data0 = mjx.put_data(m, d, impl="warp", nconmax=16, njmax=64)
        else:
            self.model = mjx.put_model(m, impl="jax")
            self._data0 = mjx.put_data(m, d, impl="jax")

    # ------------------------------------------------------------------ construction
    def _settled_data(self, m: mujoco.MjModel) -> mujoco.MjData:
        """Neutral pose, settled onto the downward weld with MuJoCo C, velocities zeroed."""
        d = mujoco.MjData(m)
        d.qpos[:7] = NEUTRAL_QPOS
        d.qpos[self._obj_qadr : self._obj_qadr + 7] = [0.6, 0.0, OBJECT_Z, 1, 0, 0, 0]
        mujoco.mj_forward(m, d)
        d.mocap_pos[self._target_mocap] = d.site_xpos[self._ee_site]
        d.mocap_quat[self._target_mocap] = DOWN_QUAT
        for _ in range(int(round(SETTLE_TIME / m.opt.timestep))):
            mujoco.mj_step(m, d)
        d.qvel[:] = 0.0
        d.qpos[self._obj_qadr : self._obj_qadr + 7] = [0.6, 0.0, OBJECT_Z, 1, 0, 0, 0]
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

    def _obs(self, data, goal: jax.Array) -> dict:
        a, v = self._obj_qadr, self._obj_vadr
        obj_pos = data.qpos[a : a + 3]
        obj_mat = _quat_to_mat(data.qpos[a + 3 : a + 7])
        obj_linvel = data.qvel[v : v + 3]  # world frame (free joint)
        obj_angvel = obj_mat @ data.qvel[v + 3 : v + 6]  # local -> world frame
        observation = jnp.concatenate(
            [
                data.site_xpos[self._ee_site],
                self._ee_linvel(data) * self.dt,
                obj_pos,
                mat_to_euler(obj_mat),
                obj_linvel * self.dt,
                obj_angvel * self.dt,
            ]
        ).astype(jnp.float32)
        return {
            "observation": observation,
            "achieved_goal": obj_pos.astype(jnp.float32),
            "desired_goal": goal.astype(jnp.float32),
        }

    # ------------------------------------------------------------------ API
    def reset(self, key: jax.Array) -> EnvState:
        """New episode: cube and goal uniform in the workspace, arm at the settled neutral pose.

        Cheap: only the cube's qpos, the goal mocap and the derived poses of those two bodies
        are written into the precomputed neutral data (no physics step).
        """
        key, k_obj, k_goal = jax.random.split(key, 3)
        lo, hi = jnp.asarray(XY_LOW), jnp.asarray(XY_HIGH)
        obj_xy = jax.random.uniform(k_obj, (2,), minval=lo, maxval=hi)
        goal_xy = jax.random.uniform(k_goal, (2,), minval=lo, maxval=hi)
        z = jnp.array([OBJECT_Z])
        obj = jnp.concatenate([obj_xy, z])
        goal = jnp.concatenate([goal_xy, z])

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
        target = ee + self.cfg.action_scale * action
        target = target.at[2].set(jnp.maximum(target[2], TARGET_Z_MIN))
        data = state.data.replace(mocap_pos=state.data.mocap_pos.at[self._target_mocap].set(target))

        model = self.model
        data = jax.lax.fori_loop(0, self.n_substeps, lambda _, d: mjx.step(model, d), data)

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
