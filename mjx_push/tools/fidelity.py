"""How close a Franka task's physics is to the report env's: replay its recorded transitions (push, slide,
pick-and-place), and run push's episode-level figures (scripted pusher, random actions) in our env.

``python -m mjx_push.tools.fidelity [--every 10 --episodes 20 --env.dynamics fast --env.task slide]``; the reference
data (``mjx_push/reference/``, ``mjx_push.tools.reference``), the replay and its step classes: docs/ENV.md,
"Fidelity"."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from mjx_push.tools.cli import PHYSICS, add_env_options, env_config
from mjx_push.tools.reference import FIGURES, TRANSITIONS, load_transitions, reference_episode_figures

CONTACT_MIN = 0.002  # m, reference cube displacement that makes a contact step
FREE_MAX = 0.0005  # m, reference cube displacement below which a step is a free move
MISSED_RATIO = 0.25  # our displacement / the reference's below which a push counts as missed
TILT_LIMIT = 57.0  # deg, a cube tilted past this is falling onto a side face
TIPPED = 20.0  # deg, an object tilted past this at a step's end counts as tipped (the replay's tipped shares)


def quat_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (..., 4), degrees."""
    dot = np.abs(np.sum(a * b, axis=-1)) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Angle between the cube's z axis and world z for w-x-y-z quaternions (..., 4), degrees."""
    x, y = q[..., 1], q[..., 2]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


def replay(env, ref: dict, batch: int = 256) -> dict:
    """Our env's end-of-step ee position, cube pose and cube speed for each reference transition."""
    import jax
    import jax.numpy as jnp

    def one(qpos_ref, qvel_ref, target, *fingers):  # fingers: (ctrl (2,)) where the task has them (pick-and-place)
        extra = {"fingers": (qpos_ref[7:9], qvel_ref[7:9], fingers[0])} if fingers else {}
        data = env.physics(env.data_at(qpos_ref[:7], qvel_ref[:7], qpos_ref[9:16], qvel_ref[9:15], target, **extra))
        pos, quat, linvel, _ = env.object_state(data)
        return env.ee_pos(data), pos, quat, linvel

    run = jax.jit(jax.vmap(one))
    n = len(ref["target"])
    cols = [ref["seed_qpos"], ref["seed_qvel"], ref["target"]] + ([ref["finger_ctrl"]] if "finger_ctrl" in ref else [])
    outs = []
    for s in range(0, n, batch):
        part = [np.asarray(c[s : s + batch], np.float32) for c in cols]
        pad = batch - len(part[0])
        part = [np.concatenate([p, np.repeat(p[-1:], pad, 0)]) if pad else p for p in part]
        outs.append([np.asarray(x)[: batch - pad] for x in run(*[jnp.asarray(p) for p in part])])
    ee, cpos, cquat, cvel = (np.concatenate([o[i] for o in outs]) for i in range(4))
    return {"ee": ee, "cube_pos": cpos, "cube_quat": cquat, "cube_speed": np.linalg.norm(cvel, axis=1)}


def transition_metrics(ref: dict, ours: dict) -> dict:
    """The replay's error figures over its contact steps and free moves (the target >= 0.01 m high)."""
    rd = np.linalg.norm(ref["next_cube_pos"] - ref["cube_pos"], axis=1)
    contact = rd > CONTACT_MIN
    free = (rd < FREE_MAX) & (ref["target"][:, 2] >= 0.01)
    od = np.linalg.norm(ours["cube_pos"] - ref["cube_pos"], axis=1)
    disp = np.linalg.norm(ours["cube_pos"] - ref["next_cube_pos"], axis=1)[contact] * 1e3
    ori = quat_angle_deg(ours["cube_quat"], ref["next_cube_quat"])[contact]
    ratio = (od / np.maximum(rd, 1e-9))[contact]
    ee = np.linalg.norm(ours["ee"] - ref["next_ee_pos"], axis=1)[free] * 1e3
    tipped, ref_tipped = tilt_deg(ours["cube_quat"]) > TIPPED, tilt_deg(ref["next_cube_quat"]) > TIPPED
    return {
        "transitions": int(len(rd)),
        "contact_steps": int(contact.sum()),
        "free_moves": int(free.sum()),
        "cube_disp_err_mm_p50": float(np.median(disp)),
        "cube_disp_err_mm_p90": float(np.percentile(disp, 90)),
        "cube_ori_err_deg_p50": float(np.median(ori)),
        "cube_ori_err_deg_p90": float(np.percentile(ori, 90)),
        "disp_ratio_p50": float(np.median(ratio)),
        "missed_push_share": float(np.mean(ratio < MISSED_RATIO)),
        "free_ee_err_mm_p50": float(np.median(ee)),
        "free_ee_err_mm_p90": float(np.percentile(ee, 90)),
        "cube_speed_end_contact_mean": float(ours["cube_speed"][contact].mean()),
        "tipped_share": float(tipped.mean()),
        "ref_tipped_share": float(ref_tipped.mean()),
        "tipped_share_contact": float(tipped[contact].mean()),
        "ref_tipped_share_contact": float(ref_tipped[contact].mean()),
    }


def episodes(env, policy, n: int, key) -> dict:
    """``n`` episodes (env semantics: end on success or at the episode length) of ``policy(obs, key)``;
    returns per-episode success, length, max tilt (step ends), and per-step free-move tracking errors
    and step-end speeds, as numpy arrays."""
    import jax
    import jax.numpy as jnp

    from mjx_push.rollout import rollout

    k_reset, k_act = jax.random.split(key)
    objects = jax.vmap(env.object_state)

    def record(s, a, nxt, live):
        target = s.obs["observation"][:, :3] + env.cfg.action_scale * jnp.clip(a, -1, 1)
        target = target.at[:, 2].set(jnp.maximum(target[:, 2], 0.0))
        (cube0, *_), (cube1, quat, linvel, angvel) = objects(s.data), objects(nxt.data)
        return dict(
            live=live,
            ee_err=jnp.linalg.norm(nxt.obs["observation"][:, :3] - target, axis=1),
            free=(jnp.linalg.norm(cube1 - cube0, axis=1) < FREE_MAX) & (target[:, 2] >= 0.01),
            quat=quat,
            cube_speed=jnp.linalg.norm(linvel, axis=1),
            cube_angspeed=jnp.linalg.norm(angvel, axis=1),
            ee_speed=jnp.linalg.norm(nxt.obs["observation"][:, 3:6], axis=1) / env.dt,
            success=nxt.info["is_success"],
        )

    run = jax.jit(lambda: rollout(env, policy, n, k_reset, record, action_key=k_act).records)
    r = {k: np.asarray(v) for k, v in run().items()}
    live = r["live"]  # (T, n)
    length = live.sum(0)
    success = np.any(r["success"] & live, axis=0)
    tilt = np.where(live, tilt_deg(r["quat"]), 0.0).max(0)
    return {
        "success": success,
        "length": length,
        "max_tilt_deg": tilt,
        "free_ee_err": r["ee_err"][live & r["free"]],
        "cube_speed": r["cube_speed"][live],
        "cube_angspeed": r["cube_angspeed"][live],
        "ee_speed": r["ee_speed"][live],
    }


def episode_figures(ep: dict) -> dict:
    t, e = ep["max_tilt_deg"], ep["free_ee_err"] * 1e3
    return {
        "episodes": int(len(t)),
        "success": float(ep["success"].mean()),
        "mean_length": float(ep["length"].mean()),
        "max_tilt_deg_p50": float(np.median(t)),
        "max_tilt_deg_p90": float(np.percentile(t, 90)),
        "max_tilt_deg_max": float(t.max()),
        "frac_tilt_gt_10": float(np.mean(t > 10)),
        "frac_tilt_gt_30": float(np.mean(t > 30)),
        "frac_tilt_gt_57": float(np.mean(t > TILT_LIMIT)),
        "free_ee_err_mm_p50": float(np.median(e)) if len(e) else float("nan"),
        "free_ee_err_mm_p90": float(np.percentile(e, 90)) if len(e) else float("nan"),
        "cube_speed_end_mean": float(ep["cube_speed"].mean()),
        "cube_angspeed_end_mean": float(ep["cube_angspeed"].mean()),
        "ee_speed_end_mean": float(ep["ee_speed"].mean()),
    }


def policies(env) -> dict:
    """The episode figures' policies: the task's scripted policy (the registry's ``scripted``) at 3 and 5 cm per
    step, and uniform random actions."""
    import importlib

    import jax

    from mjx_push.tasks import TASKS

    module, name = TASKS[env.cfg.task].scripted.split(":")
    scripted_push = getattr(importlib.import_module(module), name)

    def random(obs, key):
        return jax.random.uniform(key, (obs["observation"].shape[0], env.action_size), minval=-1.0, maxval=1.0)

    return {
        "scripted_3cm": lambda obs, key: scripted_push(obs, 0.03, env.cfg.action_scale),
        "scripted_5cm": lambda obs, key: scripted_push(obs, 0.05, env.cfg.action_scale),
        "random": random,
    }


def measure(cfg, every: int = 1, n_episodes: int = 100, seed: int = 0, reference: str | None = None) -> dict:
    """Replay every ``every``-th transition (of the recording at ``reference``, default the task's shipped one)
    and run ``n_episodes`` per policy in the env of ``cfg``."""
    import jax

    from mjx_push import make_env
    from mjx_push.tasks import TASKS

    env = make_env(cfg)
    t0 = time.time()
    ref = load_transitions(every, cfg.task, reference)
    result = {
        "env": {
            "task": cfg.task,
            "dynamics": env.dynamics.name,
            "backend": env.backend,
            "timestep": env.timestep,
            "n_substeps": env.n_substeps,
            "solver_iterations": cfg.solver_iterations,
            "ls_iterations": cfg.ls_iterations,
        },
        "reference": reference,
    }
    result["transitions"] = transition_metrics(ref, replay(env, ref))
    keys = jax.random.split(jax.random.PRNGKey(seed), 3)
    pols = policies(env) if TASKS[cfg.task].scripted else {}  # episode figures: a task with a scripted policy
    result["episodes"] = {
        name: episode_figures(episodes(env, p, n_episodes, k)) for (name, p), k in zip(pols.items(), keys)
    }
    result["seconds"] = time.time() - t0
    return result


TARGETS = {  # (key, bound, "<=" | ">=" | "in")
    "transitions": [
        ("cube_disp_err_mm_p50", 3.0, "<="),
        ("cube_disp_err_mm_p90", 12.0, "<="),
        ("cube_ori_err_deg_p50", 3.0, "<="),
        ("cube_ori_err_deg_p90", 10.0, "<="),
        ("disp_ratio_p50", (0.9, 1.1), "in"),
        ("missed_push_share", 0.03, "<="),
        ("free_ee_err_mm_p50", 2.0, "<="),
    ],
    "scripted_3cm": [("success", 0.97, ">="), ("frac_tilt_gt_57", 0.03, "<="), ("cube_speed_end_mean", 0.02, "<=")],
    "scripted_5cm": [("success", 0.97, ">="), ("frac_tilt_gt_57", 0.08, "<="), ("cube_speed_end_mean", 0.02, "<=")],
}


def meets(value: float, bound, op: str) -> bool:
    if op == "in":
        return bound[0] <= value <= bound[1]
    return value <= bound if op == "<=" else value >= bound


def report(result: dict) -> str:
    """Markdown tables: replay errors and episode figures next to the report env's, with the targets."""
    lines = [f"env: {result['env']}", "", "| replay (contact / free steps) | ours | target |", "| --- | --- | --- |"]
    tr = result["transitions"]
    for key, bound, op in TARGETS["transitions"]:
        b = f"{bound[0]}-{bound[1]}" if op == "in" else f"{op} {bound}"
        lines.append(f"| {key} | {tr[key]:.3g} {'ok' if meets(tr[key], bound, op) else 'MISSED'} | {b} |")
    lines.append(f"| contact / free steps | {tr['contact_steps']} / {tr['free_moves']} | |")
    lines.append(
        f"| tipped > {TIPPED:g} deg, all / contact steps: ours vs reference | {tr['tipped_share']:.3g} / "
        f"{tr['tipped_share_contact']:.3g} vs {tr['ref_tipped_share']:.3g} / {tr['ref_tipped_share_contact']:.3g} | |"
    )
    if not result["episodes"]:
        return "\n".join(lines + ["", "episode figures: only for a task with a scripted policy (push)"])
    ref = reference_episode_figures()
    lines += [
        "",
        "| episodes | " + " | ".join(f"{n} ours / report env" for n in result["episodes"]) + " |",
        "| --- |" + " --- |" * len(result["episodes"]),
    ]
    for key in next(iter(result["episodes"].values())):
        cells = [f"{result['episodes'][n][key]:.3g} / {ref[n][key]:.3g}" for n in result["episodes"]]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--every", type=int, default=1, help="replay every N-th reference transition")
    p.add_argument("--episodes", type=int, default=100, help="episodes per policy")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reference", default=None, help="replay this recording of the task (default: the shipped one)")
    add_env_options(p, ("task",) + PHYSICS)
    p.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = p.parse_args(argv)
    if args.every < 1 or args.episodes < 1:
        p.error("--every and --episodes must be >= 1")
    result = measure(env_config(args), args.every, args.episodes, args.seed, args.reference)
    print(report(result))
    print(f"({result['seconds']:.0f} s)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)


__all__ = [  # what mjx_push.fidelity, the documented name, exports
    "episode_figures",
    "episodes",
    "load_transitions",
    "main",
    "measure",
    "policies",
    "reference_episode_figures",
    "replay",
    "report",
    "transition_metrics",
    "CONTACT_MIN",
    "FREE_MAX",
    "TRANSITIONS",
    "FIGURES",
    "TIPPED",
]


if __name__ == "__main__":
    main()
