"""Offscreen rendering (mjx_push.render: EGL, else OSMesa) and video writing (mjx-push video)."""

import os

import mujoco
import numpy as np
import pytest

from mjx_push import gl, render

W, H = 160, 120


try:
    _BACKEND = gl.ensure_backend()  # EGL, else OSMesa (or the MUJOCO_GL you set)
    _WHY = ""
except gl.RenderBackendError as e:
    _BACKEND, _WHY = "", str(e)
if _WHY:
    if os.environ.get("MJX_PUSH_REQUIRE_RENDER") == "1":  # CI: a broken render stack must fail, not skip
        raise RuntimeError(_WHY)
    pytest.skip(_WHY, allow_module_level=True)


def _names(m, objtype, n):
    return [mujoco.mj_id2name(m, objtype, i) for i in range(n)]


@pytest.fixture(scope="module")
def scene(push_env):
    """(physics model, render model, settled neutral qpos, a goal away from the cube)."""
    qpos = np.array(push_env.mj_data0.qpos)  # arm settled at the neutral pose, cube at (0.6, 0, 0.02)
    goal = np.array([0.68, 0.08, 0.02])
    return push_env.mj_model, render.render_model(push_env), qpos, goal


@pytest.fixture(scope="module")
def renderer(scene):
    r = render.SceneRenderer(scene[1], W, H)
    yield r
    r.close()


def test_backend_chosen():
    assert _BACKEND == os.environ["MUJOCO_GL"] == gl.ensure_backend()
    assert _BACKEND in ("egl", "osmesa", "glfw", "glx")


def test_backend_falls_back_in_order(monkeypatch):
    """The first candidate that works is used; the ones before it are only tried."""
    monkeypatch.setattr(gl, "_CHOSEN", None)
    monkeypatch.setenv("MUJOCO_GL", "")
    tried = []

    def probe(b):
        tried.append(b)
        return "" if b == "second" else f"{b} is broken"

    assert gl.ensure_backend(("first", "second", "third"), probe=probe) == "second"
    assert tried == ["first", "second"]
    assert os.environ["MUJOCO_GL"] == "second"


def test_no_backend_is_one_line_with_the_fix(monkeypatch):
    monkeypatch.setattr(gl, "_CHOSEN", None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with pytest.raises(gl.RenderBackendError) as e:
        gl.ensure_backend(probe=lambda b: f"ImportError: no {b} here")
    msg = str(e.value)
    assert "\n" not in msg
    assert "MUJOCO_GL=egl: ImportError: no egl here" in msg and "MUJOCO_GL=osmesa: ImportError: no osmesa here" in msg
    assert "libosmesa6" in msg and "libegl-mesa0" in msg
    monkeypatch.setenv("MUJOCO_GL", "osmesa")  # a backend the user set is the only one tried
    with pytest.raises(gl.RenderBackendError, match="the MUJOCO_GL you set does not work"):
        gl.ensure_backend(probe=lambda b: "broken")


_NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/egl_vendor.json"}  # hides every EGL driver


def test_probe_reports_a_broken_backend():
    """A real probe (fresh interpreter) of EGL with every EGL driver hidden fails with a reason."""
    why = gl.probe_backend("egl", env={**os.environ, **_NO_EGL})
    assert why and "\n" not in why


def test_video_refuses_before_compiling_without_a_backend(tmp_path):
    """mjx-push video on a host whose only backend is broken: one error line and exit 2, before it reads the
    run (here not a run at all, which would be a different error) or compiles anything."""
    import subprocess
    import sys

    env = {**os.environ, **_NO_EGL, "MUJOCO_GL": "egl"}
    p = subprocess.run(
        [sys.executable, "-m", "agents", "video", str(tmp_path), "--out", str(tmp_path / "v.mp4")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot render offscreen, the MUJOCO_GL you set"), p.stderr
    assert "libosmesa6" in lines[0]
    assert not (tmp_path / "v.mp4").exists()  # tmp_path is no run: the GL check came before reading it


def test_render_model_is_the_physics_model_dressed(scene):
    phys, vis, qpos, goal = scene
    assert (vis.nq, vis.nv, vis.nbody, vis.njnt, vis.nmocap) == (phys.nq, phys.nv, phys.nbody, phys.njnt, phys.nmocap)
    J, B = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY
    assert _names(vis, J, vis.njnt) == _names(phys, J, phys.njnt)
    assert _names(vis, B, vis.nbody) == _names(phys, B, phys.nbody)
    np.testing.assert_array_equal(vis.jnt_qposadr, phys.jnt_qposadr)
    np.testing.assert_array_equal(vis.body_mocapid, phys.body_mocapid)
    np.testing.assert_allclose(vis.body_pos, phys.body_pos, atol=1e-12)
    assert np.all(vis.geom_contype == 0) and np.all(vis.geom_conaffinity == 0)
    assert vis.npair == 0 and vis.neq == 0  # only mj_forward-ed, never stepped
    assert vis.geom_size[vis.geom("goal_marker").id, 0] == pytest.approx(0.05)
    assert {vis.camera(i).name for i in range(vis.ncam)} == set(render.CAMERAS)


@pytest.mark.parametrize("task", ["slide", "pick_and_place"])
def test_every_franka_task_renders_from_its_own_model(task):
    """One frame of each task's neutral state, from the task's own model: its object (red) and the goal (green)."""
    import mjx_push

    env = mjx_push.make_env(mjx_push.EnvConfig(task=task, backend="mujoco"))
    with render.SceneRenderer(render.render_model(env), W, H) as r:
        img = r.frame(np.array(env.mj_data0.qpos), np.array([0.68, 0.08, env.task.object_z]))
    assert img.std() > 20 and _red(img).sum() >= 4 and _green(img).sum() >= 8


def test_the_point_task_is_drawn_from_above():
    """The point task (no MuJoCo model): its frame shows the point (red) and the goal disc (green), where they are."""
    import mjx_push

    env = mjx_push.make_env(mjx_push.EnvConfig(task="point", distance_threshold=0.1))
    with render.renderer(env, W, H) as r:
        img = r.frame(np.array([-0.5, 0.5]), np.array([0.5, -0.5]))
        frames = r.frames(np.zeros((3, 2)), np.zeros((3, 2)))
    red, green = np.argwhere(_red(img)).mean(0), np.argwhere(_green(img)).mean(0)
    assert red[0] < H / 2 < green[0] and red[1] < W / 2 < green[1]  # up-left and down-right of the centre
    assert frames.shape == (3, H, W, 3)
    with pytest.raises(ValueError, match="must be"):
        r.frame(np.zeros(3), np.zeros(2))


def _red(img):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 110) & (g < 70) & (b < 70)


def _green(img):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (g > r + 40) & (g > b + 40)


@pytest.mark.parametrize("camera", ["front", "workspace"])
def test_neutral_frame_shows_arm_cube_goal(scene, renderer, camera):
    _, _, qpos, goal = scene
    img = renderer.frame(qpos, goal, camera)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert img.std() > 20  # not blank
    assert _red(img).sum() >= 4, "the red cube is not visible"
    assert _green(img).sum() >= 8, "the green goal marker is not visible"
    # The goal marker follows the goal: moving it away changes where the green pixels are.
    moved = renderer.frame(qpos, goal + np.array([-0.2, -0.2, 0.0]), camera)
    assert not np.array_equal(np.argwhere(_green(moved)).mean(0).round(), np.argwhere(_green(img)).mean(0).round())


def test_render_frames_and_errors(scene, push_env):
    _, _, qpos, goal = scene
    qs = np.stack([qpos, qpos])
    qs[1, 7] += 0.05  # cube moves 5 cm in x
    frames = render.render_frames(push_env, qs, np.stack([goal, goal]), W, H, camera="top")
    assert frames.shape == (2, H, W, 3)
    assert not np.array_equal(frames[0], frames[1])
    with pytest.raises(ValueError, match="camera"):
        render.render_frames(push_env, qs, np.stack([goal, goal]), W, H, camera="nope")
    with pytest.raises(ValueError, match="qpos"):
        render.render_frames(push_env, qs[:, :5], np.stack([goal, goal]), W, H)


def test_render_tiled_shape(scene, push_env):
    _, _, qpos, goal = scene
    trajs = [(np.stack([qpos] * n), np.stack([goal] * n)) for n in (3, 2, 1)]
    frames = render.render_tiled(push_env, trajs, cols=2, width=64, height=48, pad=2)
    assert frames.shape == (3, 2 * 48 + 2, 2 * 64 + 2, 3)
    assert np.all(frames[:, 50:, 66:] == 255)  # the empty fourth tile is white
    assert frames[:, :48, :64].std() > 10
    np.testing.assert_array_equal(frames[2, 50:, :64], frames[0, 50:, :64])  # a short episode holds


def test_write_mp4_and_gif(tmp_path):
    import imageio.v3 as iio

    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (5, 49, 65, 3), dtype=np.uint8)  # odd sizes: the MP4 writer pads
    mp4 = render.write_video(frames, str(tmp_path / "v.mp4"), fps=10)
    gif = render.write_video(frames, str(tmp_path / "v.gif"), fps=10)
    assert os.path.getsize(mp4) > 0 and os.path.getsize(gif) > 0
    back = iio.imread(mp4)
    assert back.shape == (5, 50, 66, 3)
    g = iio.imread(gif)
    assert g.shape[0] == 5 and g.shape[1:3] == (49, 65)
    with pytest.raises(ValueError, match="extension"):
        render.write_video(frames, str(tmp_path / "v.avi"))


def test_rollout_records_episodes(push_env):
    """agents.tools.video.episode_frames: deterministic episodes with qpos per step (a fixed-action policy)."""
    import jax.numpy as jnp

    from agents.tools.video import episode_frames

    policy = lambda obs: jnp.zeros(obs.shape[:-1] + (3,)).at[..., 2].set(-1.0)  # noqa: E731  push down
    trajs = episode_frames(push_env, policy, episodes=2, seed=0)
    assert len(trajs) == 2
    for q, g in trajs:
        assert q.shape[1] == push_env.mj_model.nq and g.shape == (q.shape[0], 3)
        assert 2 <= q.shape[0] <= push_env.episode_length + 1
        assert np.abs(q[-1, :7] - q[0, :7]).max() > 1e-3  # the arm moved
    again = episode_frames(push_env, policy, episodes=2, seed=0)
    np.testing.assert_array_equal(trajs[0][0], again[0][0])


def test_a_task_that_cannot_render_is_refused_by_name(monkeypatch):
    """Every task renders today; one marked otherwise is refused by the one check every renderer, the video and
    Gymnasium's rgb_array use, naming the tasks that do."""
    import dataclasses

    from mjx_push import tasks

    monkeypatch.setitem(tasks.TASKS, "slide", dataclasses.replace(tasks.TASKS["slide"], render=False))
    tasks.check_renders("push")
    with pytest.raises(ValueError, match=r"env.task='slide' cannot be rendered; the tasks that render: \('push',"):
        tasks.check_renders("slide")
    assert "slide" not in tasks.rendered()


def test_video_steps_the_engine_asked_for(monkeypatch, tmp_path):
    """`mjx-push video --env.backend X` steps the policy's episodes on X; without it, on its env config's."""
    from conftest import ROOT

    from agents.tools import video

    class Stop(Exception):
        pass

    seen = []

    def stop(env, *args):
        seen.append(env.backend)
        raise Stop

    monkeypatch.setattr(video, "episode_frames", stop)
    path = os.path.join(ROOT, "policies", "sac_push_gpu_fast", "policy.msgpack")
    for backend in ("mjx", None):
        with pytest.raises(Stop):
            video.make_video(None, str(tmp_path / "v.gif"), episodes=1, policy_path=path, backend=backend)
    assert seen == ["mjx", "mujoco"]  # the file's env says auto: MuJoCo C on this CPU
