"""FrankaPush's physics against the report env's recorded transitions (mjx_push.fidelity).

A few hundred transitions are replayed in the default (report) dynamics; the bounds are looser than
the full benchmark's targets (docs/ENV.md) but fail for the fast dynamics, whose pushes move the cube
0.7x as far and whose steps end mid-motion.
"""

import numpy as np
import pytest

from mjx_push import EnvConfig, fidelity, make_env


@pytest.fixture(scope="module")
def replayed(push_env):
    ref = fidelity.load_transitions(every=20)  # 283 transitions, 73 contact steps
    return ref, fidelity.replay(push_env, ref, batch=288)


def test_reference_data_ships_with_the_package():
    ref = fidelity.load_transitions()
    assert len(ref["target"]) == 5645 and ref["seed_qpos"].shape == (5645, 16)
    assert set(fidelity.reference_episode_figures()) == {"scripted_3cm", "scripted_5cm", "random"}


def test_replay_matches_the_report_env(replayed):
    ref, ours = replayed
    m = fidelity.transition_metrics(ref, ours)
    assert m["contact_steps"] >= 60 and m["free_moves"] >= 150
    assert m["cube_disp_err_mm_p50"] < 8.0, m
    assert 0.85 <= m["disp_ratio_p50"] <= 1.2, m
    assert m["missed_push_share"] <= 0.1, m
    assert m["free_ee_err_mm_p50"] < 2.0, m  # the servo-held arm stops where the report env's does
    assert m["cube_speed_end_contact_mean"] < 0.02, m  # steps end at rest


def test_fast_dynamics_fails_the_same_bounds():
    """The bounds above can fail: the fast dynamics (gravity-compensated arm, 0.04 s steps) misses them."""
    env = make_env(EnvConfig(dynamics="fast"))
    ref = fidelity.load_transitions(every=20)
    m = fidelity.transition_metrics(ref, fidelity.replay(env, ref, batch=288))
    assert m["disp_ratio_p50"] < 0.85 or m["cube_speed_end_contact_mean"] > 0.02, m


def test_metrics_on_hand_made_arrays():
    """Contact / free classification, missed pushes and errors on three synthetic transitions."""
    ref = {
        "cube_pos": np.zeros((3, 3)),
        "next_cube_pos": np.array([[0.01, 0, 0], [0.0001, 0, 0], [0.02, 0, 0]]),
        "next_cube_quat": np.tile([1.0, 0, 0, 0], (3, 1)),
        "next_ee_pos": np.array([[0, 0, 0.1]] * 3),
        "target": np.array([[0, 0, 0.1]] * 3),
    }
    ours = {
        "cube_pos": np.array([[0.012, 0, 0], [0, 0, 0], [0.004, 0, 0]]),
        "cube_quat": np.tile([1.0, 0, 0, 0], (3, 1)),
        "ee": np.array([[0, 0, 0.1], [0, 0, 0.103], [0, 0, 0.1]]),
        "cube_speed": np.array([0.1, 0.0, 0.3]),
    }
    m = fidelity.transition_metrics(ref, ours)
    assert m["contact_steps"] == 2 and m["free_moves"] == 1
    assert np.isclose(m["cube_disp_err_mm_p50"], 9.0)  # errors 2 mm and 16 mm
    assert np.isclose(m["missed_push_share"], 0.5)  # 0.004 / 0.02 < 0.25
    assert np.isclose(m["free_ee_err_mm_p50"], 3.0)
    assert np.isclose(m["cube_speed_end_contact_mean"], 0.2)


def test_mujoco_c_backend_agrees_with_mjx(replayed):
    """env.backend=mujoco replays the same transitions as MJX (the default) to within the simulators'
    own spread: the same free moves to 0.5 mm, pushes that move the cube alike, and both meet the
    report-env bounds above."""
    ref, ours = replayed
    c = fidelity.replay(make_env(EnvConfig(backend="mujoco")), ref)
    m = fidelity.transition_metrics(ref, c)
    assert m["cube_disp_err_mm_p50"] < 8.0 and 0.85 <= m["disp_ratio_p50"] <= 1.2 and m["missed_push_share"] <= 0.1, m
    assert m["free_ee_err_mm_p50"] < 2.0 and m["cube_speed_end_contact_mean"] < 0.02, m
    rd = np.linalg.norm(ref["next_cube_pos"] - ref["cube_pos"], axis=1)
    free = (rd < fidelity.FREE_MAX) & (ref["target"][:, 2] >= 0.01)
    contact = rd > fidelity.CONTACT_MIN
    ee_gap = np.linalg.norm(c["ee"] - ours["ee"], axis=1)[free] * 1e3
    assert np.median(ee_gap) < 0.5, np.median(ee_gap)
    cube_gap = np.linalg.norm(c["cube_pos"] - ours["cube_pos"], axis=1)[contact] * 1e3
    assert np.median(cube_gap) < 5.0, np.median(cube_gap)


@pytest.mark.parametrize("task,action_size", [("slide", 3), ("pick_and_place", 4)])
def test_slide_and_pick_and_place_reference_data(task, action_size):
    """The report env's slide and pick-and-place transitions ship with the package and keep its control rules."""
    import os

    z = np.load(os.path.join(os.path.dirname(fidelity.TRANSITIONS), f"franka_{task}_transitions.npz"))
    n = len(z["action"])
    assert n > 2000 and z["seed_qpos"].shape == (n, 16) and z["action"].shape == (n, action_size)
    target = z["seed_ee_pos"] + 0.05 * np.clip(z["action"][:, :3], -1, 1)
    target[:, 2] = np.maximum(target[:, 2], 0.0)
    np.testing.assert_allclose(z["target"], target, atol=1e-6)  # the mocap target the env set (float32-rounded)
    fingers = z["next_ctrl"][:, -2:]
    if action_size == 3:
        assert np.all(fingers == 0.0)  # the gripper held shut
    else:
        width = z["seed_qpos"][:, 7] + z["seed_qpos"][:, 8] + 0.2 * z["action"][:, 3]
        np.testing.assert_allclose(fingers, np.clip(width / 2, 0, 0.04)[:, None].repeat(2, 1), atol=1e-7)
    assert set(np.unique(z["policy"])) == {0, 1, 2}


def test_every_franka_task_has_reference_transitions_in_one_layout():
    """push, slide and pick-and-place load under the same keys (the object's as cube_*); the gripper's commands only
    where it moves; a task without recordings is refused by name."""
    keys = {"cube_pos", "next_cube_pos", "next_cube_quat", "next_ee_pos", "target", "seed_qpos", "seed_qvel"}
    for task, n, fingers in (("push", 57, False), ("slide", 41, False), ("pick_and_place", 27, True)):
        ref = fidelity.load_transitions(every=100, task=task)
        assert keys <= set(ref) and len(ref["target"]) == n and ("finger_ctrl" in ref) == fingers, task
        assert ref["seed_qpos"].shape == (n, 16) and np.all(np.linalg.norm(ref["next_cube_quat"], axis=1) > 0.99)
    with pytest.raises(ValueError, match="env.task='point' has no reference transitions"):
        fidelity.load_transitions(task="point")


def test_another_recording_loads_from_its_path(tmp_path):
    """``--reference PATH``: a recording in the shipped layout (here a copy of slide's first rows) loads as the
    task's does, and the replay figures count its tipped objects; a missing file is refused by name."""
    from mjx_push.tools.reference import transitions_path

    z = np.load(transitions_path("slide"))
    path = tmp_path / "strikes.npz"
    np.savez(path, **{k: z[k][:200] for k in z.files})
    ref = fidelity.load_transitions(every=10, task="slide", path=str(path))
    ship = fidelity.load_transitions(every=10, task="slide")
    assert all(np.array_equal(ref[k], ship[k][:20]) for k in ref)
    ours = {"ee": ref["next_ee_pos"], "cube_pos": ref["next_cube_pos"], "cube_speed": np.zeros(20)}
    ours["cube_quat"] = np.tile([np.cos(np.radians(15)), np.sin(np.radians(15)), 0.0, 0.0], (20, 1))  # 30 deg tilt
    m = fidelity.transition_metrics(ref, ours)
    assert m["tipped_share"] == 1.0 and m["ref_tipped_share"] == 0.0
    with pytest.raises(ValueError, match="no reference transitions at"):
        fidelity.load_transitions(task="slide", path=str(tmp_path / "none.npz"))


def test_pick_and_place_replays_its_fingers():
    """The replay's state carries the report state's finger joints and their commands into our env."""
    import jax

    env = make_env(EnvConfig(task="pick_and_place", backend="mujoco"))
    ref = fidelity.load_transitions(every=50, task="pick_and_place")
    q, v, t, c = (ref[k] for k in ("seed_qpos", "seed_qvel", "target", "finger_ctrl"))
    data = jax.vmap(env.data_at)(q[:, :7], v[:, :7], q[:, 9:16], v[:, 9:15], t, (q[:, 7:9], v[:, 7:9], c))
    np.testing.assert_allclose(np.asarray(jax.vmap(env.finger_width)(data)), q[:, 7] + q[:, 8], atol=1e-6)
    assert np.ptp(c) > 0.02  # open and shut commands both
    np.testing.assert_allclose(np.asarray(data.ctrl)[:, env._finger_act], c, atol=1e-7)


@pytest.mark.parametrize("task", ["slide", "pick_and_place"])
def test_report_env_tasks_replay_on_the_report_dynamics(task):
    """Slide's and pick-and-place's recorded transitions (every 5th) replayed in MuJoCo C: on their default (report)
    dynamics the object moves as there and the ee stops where it stopped; on the fast dynamics it does not (slide's
    struck puck barely starts in a 0.04 s step; pick-and-place's ee stops short)."""
    ref = fidelity.load_transitions(5, task)
    for dynamics, meets in ((None, True), ("fast", False)):
        env = make_env(EnvConfig(task=task, backend="mujoco", dynamics=dynamics))
        m = fidelity.transition_metrics(ref, fidelity.replay(env, ref))
        holds = (
            m["cube_disp_err_mm_p50"] < 4.0 and 0.85 <= m["disp_ratio_p50"] <= 1.15 and m["free_ee_err_mm_p50"] < 2.0
        )
        assert holds == meets and m["contact_steps"] >= 40, (dynamics, m)


def test_slide_on_mujoco_c_strikes_as_the_report_env():
    """Slide's shipped strikes (every 2nd transition) on MuJoCo C: the report env's cylinder puck collided with
    libccd's MPR (the report env's MuJoCo 2.3.3's convex collision) moves as it moved there (p50 under 1 mm); MJX's
    prism stand-in, or the cylinder under MuJoCo 3's native convex collision, does not (p50 over 1.5 mm or a
    quarter more missed strikes)."""
    import mujoco

    ref = fidelity.load_transitions(2, "slide")
    env = make_env(EnvConfig(task="slide", backend="mujoco"))
    native = env.spec().compile()
    native.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
    shipped = fidelity.transition_metrics(ref, fidelity.replay(env, ref))
    assert shipped["cube_disp_err_mm_p50"] < 1.0 and shipped["missed_push_share"] < 0.03, shipped
    for model in (env.mjx_model, native):
        m = fidelity.transition_metrics(ref, fidelity.replay(env.with_engine(model), ref))
        worse = m["cube_disp_err_mm_p50"] > 1.5 or m["missed_push_share"] > 1.25 * shipped["missed_push_share"]
        assert worse and m["contact_steps"] == shipped["contact_steps"], m
