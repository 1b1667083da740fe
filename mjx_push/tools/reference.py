"""The report env's recorded data (``mjx_push/reference/``, its README says how each file was made), loaded in one
layout for every task: ``load_transitions(every, task)`` and push's episode figures."""

from __future__ import annotations

import json
import os

import numpy as np

REFERENCE_DIR = os.path.join(os.path.dirname(os.path.dirname(__file__)), "reference")
TRANSITIONS = os.path.join(REFERENCE_DIR, "franka_push_transitions.npz")
FIGURES = os.path.join(REFERENCE_DIR, "reference_figures.json")
KEYS = ("cube_pos", "next_cube_pos", "next_cube_quat", "next_ee_pos", "target", "seed_qpos", "seed_qvel")
# the slide and pick-and-place recordings' names for KEYS' object entries
OBJECT_KEYS = {"cube_pos": "object_pos", "next_cube_pos": "next_object_pos", "next_cube_quat": "next_object_quat"}


def transitions_path(task: str = "push") -> str:
    return os.path.join(REFERENCE_DIR, f"franka_{task}_transitions.npz")


def load_transitions(every: int = 1, task: str = "push", path: str | None = None) -> dict:
    """Every ``every``-th reference transition of ``task``, as numpy arrays under ``KEYS`` (the object's as
    ``cube_*``), and ``finger_ctrl`` (N, 2) where the gripper moves (pick-and-place); ValueError without data.
    ``path``: another recording of ``task`` in the same layout (``scripts/interop/record_report_env.py --policy``)."""
    if path is not None:
        if not os.path.exists(path):
            raise ValueError(f"no reference transitions at {path!r}")
    else:
        path = transitions_path(task)
    if not os.path.exists(path):
        have = sorted(
            f[len("franka_") : -len("_transitions.npz")] for f in os.listdir(REFERENCE_DIR) if f.endswith(".npz")
        )
        raise ValueError(f"env.task={task!r} has no reference transitions; the tasks with some: {have}")
    z = np.load(path)
    out = {k: z[k if k in z.files else OBJECT_KEYS[k]][::every] for k in KEYS}
    if "next_ctrl" in z and np.any(z["next_ctrl"][:, -2:]):
        out["finger_ctrl"] = z["next_ctrl"][::every, -2:]
    return out


def reference_episode_figures() -> dict:
    """The report env's figures, in ``episode_figures``' keys."""
    runs = json.load(open(FIGURES))["runs"]
    out = {}
    for name, r in runs.items():
        t, e = r["max_tilt_deg"], r["free_track_err_mm"]
        out[name] = {
            "episodes": r["episodes"],
            "success": r["success"],
            "mean_length": r["mean_length"],
            "max_tilt_deg_p50": t["p50"],
            "max_tilt_deg_p90": t["p90"],
            "max_tilt_deg_max": t["max"],
            "frac_tilt_gt_10": t["frac_gt_10deg"],
            "frac_tilt_gt_30": t["frac_gt_30deg"],
            "frac_tilt_gt_57": t["frac_gt_57deg"],
            "free_ee_err_mm_p50": e["p50"],
            "free_ee_err_mm_p90": e["p90"],
            "cube_speed_end_mean": r["cube_speed_end_mps"]["mean"],
            "cube_angspeed_end_mean": r["cube_angspeed_end_radps"]["mean"],
            "ee_speed_end_mean": r["ee_speed_end_mps"]["mean"],
        }
    return out
