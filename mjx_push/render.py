"""Offscreen rendering of FrankaPush states with MuJoCo's renderer (see docs/VIDEOS.md).

The physics model (push.xml) is drawn through a separate visual model (push_render.xml) with
the same bodies and joints, so a physics ``qpos`` and goal map 1:1 onto it:

    frames = render_frames(qpos (T, 14), goals (T, 3), width=480, height=360, camera="front")
    grid = render_tiled([(qpos_a, goals_a), (qpos_b, goals_b), ...], cols=2)

OpenGL backend: MuJoCo picks its GL context from ``MUJOCO_GL`` when ``mujoco`` is first
imported. Unless you set it yourself, this module sets ``MUJOCO_GL=egl`` where an NVIDIA GPU is
visible (``/dev/nvidia0``) and ``osmesa`` (software, needs the ``libosmesa6`` system package)
otherwise. If ``mujoco`` was imported before that choice could be made, the renderer's context
class is switched to the chosen backend instead.
"""

from __future__ import annotations

import os
import sys

_GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")


def default_gl_backend() -> str:
    """``egl`` on a host with an NVIDIA device, else ``osmesa``."""
    return "egl" if os.path.exists("/dev/nvidia0") else "osmesa"


def configure_gl() -> str:
    """Choose the OpenGL backend (keeps a user-set ``MUJOCO_GL``); returns the backend name."""
    backend = os.environ.get("MUJOCO_GL", "").lower().strip() or default_gl_backend()
    os.environ["MUJOCO_GL"] = backend
    if backend == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    elif backend == "egl":
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    if "mujoco" in sys.modules:  # too late for MUJOCO_GL: swap the context class the renderer uses
        from mujoco.rendering.classic import gl_context

        if getattr(gl_context, "_MUJOCO_GL", None) != backend and backend in ("egl", "osmesa"):
            if backend == "egl":
                from mujoco.egl import GLContext
            else:
                from mujoco.osmesa import GLContext
            gl_context.GLContext = GLContext
    return backend


GL_BACKEND = configure_gl()

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

ASSETS = os.path.join(os.path.dirname(__file__), "assets")
RENDER_XML_PATH = os.path.join(ASSETS, "push_render.xml")
CAMERAS = ("front", "workspace", "side", "top")  # cameras of push_render.xml


def load_render_model(distance_threshold: float = 0.05) -> mujoco.MjModel:
    """The visual model; the goal sphere and disc get radius ``distance_threshold`` (m)."""
    m = mujoco.MjModel.from_xml_path(RENDER_XML_PATH)
    m.geom_size[m.geom("goal_marker").id, 0] = distance_threshold
    m.geom_size[m.geom("goal_disc").id, 0] = distance_threshold
    return m


class SceneRenderer:
    """One offscreen renderer of the visual model (reuse it across frames; ``close()`` at the end)."""

    def __init__(self, width: int = 480, height: int = 360, distance_threshold: float = 0.05, model=None):
        if not (isinstance(width, int) and isinstance(height, int) and width >= 16 and height >= 16):
            raise ValueError(f"width={width!r}, height={height!r} are not allowed; both must be integers >= 16")
        self.model = model if model is not None else load_render_model(distance_threshold)
        m = self.model
        if width > m.vis.global_.offwidth or height > m.vis.global_.offheight:
            raise ValueError(
                f"{width}x{height} is not allowed; the offscreen buffer is "
                f"{m.vis.global_.offwidth}x{m.vis.global_.offheight} (push_render.xml <global offwidth/offheight>)"
            )
        self.data = mujoco.MjData(m)
        self.renderer = mujoco.Renderer(m, height=height, width=width)
        self.width, self.height = width, height
        self._goal_mocap = int(m.body_mocapid[m.body("goal").id])
        self._target_mocap = int(m.body_mocapid[m.body("target").id])

    def _camera(self, camera):
        if isinstance(camera, str):
            if camera not in CAMERAS:
                raise ValueError(f"camera={camera!r} is not allowed; choose one of {CAMERAS} or pass an MjvCamera")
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

    def frames(self, qpos, goals, camera="front") -> np.ndarray:
        qpos, goals = np.asarray(qpos), np.asarray(goals)
        if qpos.ndim != 2 or goals.shape != (qpos.shape[0], 3):
            raise ValueError(f"qpos {qpos.shape} and goals {goals.shape} must be (T, nq) and (T, 3)")
        return np.stack([self.frame(q, g, camera) for q, g in zip(qpos, goals)])

    def close(self):
        self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def render_frames(qpos, goals, width: int = 480, height: int = 360, camera="front", distance_threshold: float = 0.05):
    """(T, H, W, 3) uint8 frames of a trajectory: ``qpos`` (T, nq) physics states, ``goals`` (T, 3)."""
    with SceneRenderer(width, height, distance_threshold) as r:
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
    trajectories,
    cols: int = 2,
    width: int = 320,
    height: int = 240,
    camera="front",
    distance_threshold: float = 0.05,
    pad: int = 2,
) -> np.ndarray:
    """Frames of a grid of environments: ``trajectories`` is a list of ``(qpos (T_i, nq), goals (T_i, 3))``.

    Returns (max T_i, H_grid, W_grid, 3) uint8; a shorter trajectory holds its last frame.
    """
    if not trajectories:
        raise ValueError("trajectories is empty; pass at least one (qpos, goals) pair")
    if not (isinstance(cols, int) and cols >= 1):
        raise ValueError(f"cols={cols!r} is not allowed; it must be an integer >= 1")
    with SceneRenderer(width, height, distance_threshold) as r:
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
    # H.264 with yuv420p needs even sizes: pad by one pixel where needed.
    h, w = frames.shape[1:3]
    frames = np.pad(frames, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)), mode="edge")
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=1) as wr:
        for f in frames:
            wr.append_data(f)
