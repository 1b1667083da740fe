"""Offscreen rendering of the Franka tasks' states (docs/VIDEOS.md): a physics ``qpos`` and goal drawn through the
task's own model dressed for the camera (``render_model``), so every physics state maps onto it 1:1."""

from __future__ import annotations

import os

import mujoco
import numpy as np

from mjx_push.gl import ensure_backend

CAMERAS = {  # name: (pos, xyaxes, fovy) in the world frame of every Franka task
    "front": ((1.35, -0.85, 0.85), (0.6866, 0.7270, 0, -0.3171, 0.2995, 0.8999), 45),
    "workspace": ((1.2, -0.62, 0.62), (0.7071, 0.7071, 0, -0.3607, 0.3607, 0.8601), 40),
    "side": ((0.5, -1.45, 0.7), (0.9994, 0.0345, 0, -0.0102, 0.2961, 0.9551), 45),
    "top": ((1.05, 0, 1.25), (0.0, 1.0, 0, -0.9409, 0.0, 0.3387), 45),
}
MAX_SIZE = (1920, 1080)  # the offscreen buffer of one tile, pixels
OBJECT_RGBA = (0.85, 0.1, 0.1, 1.0)
GOAL_RGBA, GOAL_DISC_RGBA = (0.1, 0.85, 0.2, 0.35), (0.1, 0.75, 0.2, 0.55)


def dress(spec: mujoco.MjSpec, distance_threshold: float) -> mujoco.MjSpec:
    """A task's ``MjSpec`` made for the camera, in place: sky and lights, a checkered table top at the floor's z = 0
    on a wooden slab, a red object, the goal as a green sphere and disc of radius ``distance_threshold`` (so "the
    object is inside the green" is the success test), the cameras of ``CAMERAS``, and no collisions (the model is
    only ``mj_forward``-ed). Bodies and joints stay the task's: its physics ``qpos`` is this model's."""
    g = spec.visual.global_
    g.offwidth, g.offheight, g.azimuth, g.elevation = MAX_SIZE[0], MAX_SIZE[1], 150, -25
    spec.visual.quality.shadowsize, spec.visual.quality.offsamples = 2048, 4
    spec.visual.headlight.ambient, spec.visual.headlight.diffuse = [0.3] * 3, [0.25] * 3
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.86, 0.9, 0.95], rgb2=[0.55, 0.62, 0.72], width=256, height=256)  # fmt: skip
    spec.add_texture(name="checker", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.86, 0.86, 0.83], rgb2=[0.7, 0.72, 0.75], width=256, height=256)  # fmt: skip
    top = spec.add_material(name="tabletop", texrepeat=[14, 12], specular=0.05, reflectance=0)
    top.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
    for geom in spec.geoms:
        geom.contype = geom.conaffinity = 0
    for item in list(spec.pairs) + list(spec.equalities) + list(spec.lights):
        spec.delete(item)
    floor = spec.geom("floor")
    floor.size, floor.pos, floor.material, floor.rgba = [0.7, 0.6, 0.05], [0.35, 0.0, 0.0], "tabletop", [1, 1, 1, 1]
    world = spec.worldbody
    world.add_geom(name="table_slab", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.7, 0.6, 0.02], pos=[0.35, 0, -0.0205],
                   rgba=[0.55, 0.4, 0.27, 1], contype=0, conaffinity=0)  # fmt: skip
    for name, pos, d, diffuse, shadow in (("key", [1.2, -1.0, 2.2], [-0.45, 0.4, -0.8], 0.5, True),
                                          ("fill", [-0.6, 1.0, 1.8], [0.4, -0.4, -0.8], 0.25, False)):  # fmt: skip
        world.add_light(name=name, pos=pos, dir=d, type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                        castshadow=shadow, diffuse=[diffuse] * 3)  # fmt: skip
    for name, (pos, xyaxes, fovy) in CAMERAS.items():
        cam = world.add_camera(name=name, pos=list(pos), fovy=fovy)
        cam.alt.type, cam.alt.xyaxes = mujoco.mjtOrientation.mjORIENTATION_XYAXES, list(xyaxes)
    spec.geom("object").rgba = list(OBJECT_RGBA)
    goal, r = spec.body("goal"), float(distance_threshold)
    goal.add_geom(name="goal_marker", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0], rgba=list(GOAL_RGBA),
                  contype=0, conaffinity=0)  # fmt: skip
    goal.add_geom(name="goal_disc", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, 0.0008, 0], rgba=list(GOAL_DISC_RGBA),
                  pos=[0, 0, 0.0012 - goal.pos[2]], contype=0, conaffinity=0)  # fmt: skip
    return spec


def render_model(env, distance_threshold: float | None = None) -> mujoco.MjModel:
    """The visual model of a Franka task's env (its own ``spec()``, dressed); ``distance_threshold``: the goal's
    radius, the env's by default. ValueError for a task that does not render or has no MuJoCo model."""
    from mjx_push.tasks import TASKS, check_renders

    check_renders(env.cfg.task)
    if not TASKS[env.cfg.task].physics:
        raise ValueError(f"env.task={env.cfg.task!r} has no MuJoCo model; render.renderer(env) draws it")
    r = env.cfg.distance_threshold if distance_threshold is None else distance_threshold
    return dress(env.spec(), r).compile()


def _check_size(width, height) -> None:
    if not (isinstance(width, int) and isinstance(height, int) and width >= 16 and height >= 16):
        raise ValueError(f"width={width!r}, height={height!r} are not allowed; both must be integers >= 16")


class _Frames:
    """What every renderer shares: ``frames`` of a trajectory from its ``frame``, and closing as a context."""

    def frames(self, states, goals, camera="front") -> np.ndarray:
        """(T, H, W, 3) uint8 images of ``states`` (T, n) (``env.render_state``) with ``goals`` (T, G)."""
        states, goals = np.asarray(states), np.asarray(goals)
        if states.ndim != 2 or goals.ndim != 2 or len(goals) != len(states):
            raise ValueError(f"qpos {states.shape} and goals {goals.shape} must be (T, nq) and (T, G)")
        return np.stack([self.frame(q, g, camera) for q, g in zip(states, goals)])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def renderer(env, width: int = 480, height: int = 360):
    """The renderer of ``env``'s frames (``frame(state, goal)``, ``frames``, ``close``): its own model dressed for a
    MuJoCo task, a drawing of the plane for the point task. ValueError for a task that does not render."""
    from mjx_push.tasks import TASKS, check_renders

    check_renders(env.cfg.task)
    if not TASKS[env.cfg.task].physics:
        return PointRenderer(width, height, env.cfg.distance_threshold)
    return SceneRenderer(render_model(env), width, height)


class PointRenderer(_Frames):
    """The point task's frames: the square [-1, 1]^2 from above, the goal a green disc of radius
    ``distance_threshold``, the point a red dot (numpy only, no OpenGL)."""

    def __init__(self, width: int = 480, height: int = 360, distance_threshold: float = 0.05):
        _check_size(width, height)
        self.width, self.height, self.r = width, height, float(distance_threshold)
        self.scale = 0.45 * min(width, height)  # pixels per unit: the square fills 90 % of the shorter side
        y, x = np.mgrid[0:height, 0:width]
        self._xy = np.stack([(x - width / 2) / self.scale, (height / 2 - y) / self.scale], -1)

    def frame(self, state, goal, camera=None) -> np.ndarray:
        """(H, W, 3) uint8 image of the point at ``state`` (2,) and the goal ``goal`` (2,)."""
        state, goal = np.asarray(state, np.float64), np.asarray(goal, np.float64)
        if state.shape != (2,) or goal.shape != (2,):
            raise ValueError(f"state {state.shape} and goal {goal.shape} must be (2,) each")
        img = np.full((self.height, self.width, 3), 245, np.uint8)
        inside = np.all(np.abs(self._xy) <= 1.0, -1)
        img[inside] = (225, 228, 232)
        near = np.linalg.norm(self._xy - goal, axis=-1) <= self.r
        img[near] = (60, 190, 80)
        img[np.linalg.norm(self._xy - state, axis=-1) <= max(0.03, 3.0 / self.scale)] = (215, 30, 30)
        return img

    def close(self):
        pass


class SceneRenderer(_Frames):
    """One offscreen renderer of the visual model, reused across frames."""

    def __init__(self, model: mujoco.MjModel, width: int = 480, height: int = 360):
        _check_size(width, height)
        self.model = model  # a render_model
        m = self.model
        if width > m.vis.global_.offwidth or height > m.vis.global_.offheight:
            raise ValueError(
                f"{width}x{height} is not allowed; the offscreen buffer is "
                f"{m.vis.global_.offwidth}x{m.vis.global_.offheight} (mjx_push.render.MAX_SIZE)"
            )
        ensure_backend()
        self.data = mujoco.MjData(m)
        self.renderer = mujoco.Renderer(m, height=height, width=width)
        self.width, self.height = width, height
        self._goal_mocap = int(m.body_mocapid[m.body("goal").id])
        self._target_mocap = int(m.body_mocapid[m.body("target").id])

    def _camera(self, camera):
        if isinstance(camera, str) and camera not in CAMERAS:
            raise ValueError(f"camera={camera!r} is not allowed; choose one of {tuple(CAMERAS)} or pass an MjvCamera")
        return camera

    def frame(self, qpos, goal, camera="front") -> np.ndarray:
        """(H, W, 3) uint8 image of physics state ``qpos`` (nq,) with the goal at ``goal`` (3,)."""
        qpos = np.asarray(qpos, dtype=np.float64)
        if qpos.shape != (self.model.nq,):
            raise ValueError(f"qpos has shape {qpos.shape}; expected (nq,) = ({self.model.nq},)")
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        d.mocap_pos[self._goal_mocap] = np.asarray(goal, dtype=np.float64)
        mujoco.mj_forward(self.model, d)
        self.renderer.update_scene(d, camera=self._camera(camera))
        return self.renderer.render().copy()

    def close(self):
        self.renderer.close()


def render_frames(env, qpos, goals, width: int = 480, height: int = 360, camera="front"):
    """(T, H, W, 3) uint8 frames of a trajectory of ``env``: ``qpos`` (T, nq) states (``env.render_state``),
    ``goals`` (T, G)."""
    with renderer(env, width, height) as r:
        return r.frames(qpos, goals, camera)


def tile(images: np.ndarray, cols: int, pad: int = 2) -> np.ndarray:
    """(N, H, W, 3) -> one (rows*H + pad*(rows-1), cols*W + pad*(cols-1), 3) grid, blanks in white."""
    n, h, w, c = images.shape
    cols = max(1, min(cols, n))
    rows = -(-n // cols)
    out = np.full((rows * h + pad * (rows - 1), cols * w + pad * (cols - 1), c), 255, np.uint8)
    for i in range(n):
        r, k = divmod(i, cols)
        out[r * (h + pad) : r * (h + pad) + h, k * (w + pad) : k * (w + pad) + w] = images[i]
    return out


def render_tiled(
    env,
    trajectories,
    cols: int = 2,
    width: int = 320,
    height: int = 240,
    camera="front",
    pad: int = 2,
) -> np.ndarray:
    """(max T_i, H_grid, W_grid, 3) uint8 frames of ``trajectories`` of ``env``, a list of ``(states (T_i, nq),
    goals (T_i, G))``, one tile each; a shorter trajectory holds its last frame."""
    if not trajectories:
        raise ValueError("trajectories is empty; pass at least one (qpos, goals) pair")
    if not (isinstance(cols, int) and cols >= 1):
        raise ValueError(f"cols={cols!r} is not allowed; it must be an integer >= 1")
    with renderer(env, width, height) as r:
        per_env = [r.frames(q, g, camera) for q, g in trajectories]
    t_max = max(len(f) for f in per_env)
    grid = []
    for t in range(t_max):
        grid.append(tile(np.stack([f[min(t, len(f) - 1)] for f in per_env]), cols, pad))
    return np.stack(grid)


def write_video(frames: np.ndarray, path: str, fps: int = 25) -> str:
    """Write (T, H, W, 3) uint8 frames to ``path``: ``.mp4`` (H.264 via imageio-ffmpeg) or ``.gif``."""
    import warnings

    import imageio.v2 as imageio

    frames = np.asarray(frames, dtype=np.uint8)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".gif":
        imageio.mimsave(path, list(frames), duration=1000.0 / fps, loop=0)  # duration per frame, ms
    elif ext == ".mp4":
        with warnings.catch_warnings():  # imageio-ffmpeg starts ffmpeg; JAX warns about any fork
            warnings.filterwarnings("ignore", message="os.fork", category=RuntimeWarning)
            _write_mp4(imageio, frames, path, fps)
    else:
        raise ValueError(f"{path}: the extension {ext!r} is not allowed; use .mp4 or .gif")
    return path


def _write_mp4(imageio, frames: np.ndarray, path: str, fps: int) -> None:
    # H.264 with yuv420p needs even sizes
    h, w = frames.shape[1:3]
    frames = np.pad(frames, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)), mode="edge")
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=1) as wr:
        for f in frames:
            wr.append_data(f)
