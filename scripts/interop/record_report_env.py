"""Record reference transitions and episode figures from the original
panda_mujoco_gym FrankaSlide / FrankaPickAndPlace envs (sparse reward, v0).

Run (in a venv of the report env's own versions, mjx_push/reference/README.md):
    PYTHONPATH=<panda_mujoco_gym checkout> python scripts/interop/record_report_env.py [OUT_DIR]
Outputs (in OUT_DIR, default the current directory): franka_slide_transitions.npz,
franka_pick_and_place_transitions.npz, slide_pick_and_place_figures.json

Or episodes of an exported ONNX policy (input "obs" = [observation, desired_goal], output "action"),
deterministic, seeds SEED.. SEED + EPISODES - 1, with the same per-step rows (``policy`` = 3) into OUT_DIR/NAME:
    ... record_report_env.py OUT_DIR --policy policy.onnx --task slide --episodes 30 [--seed 0] [--name X.npz]
(needs onnxruntime; default NAME franka_<task>_<policy file stem>_transitions.npz). Prints one JSON line.
"""

import argparse
import json
import os

import gymnasium as gym
import mujoco
import numpy as np
import panda_mujoco_gym  # noqa: F401  (registers the Franka* ids)
from report_scripts import SCRIPTS  # this directory's: the scripted policies

TASKS = {
    "slide": "FrankaSlideSparse-v0",
    "pick_and_place": "FrankaPickAndPlaceSparse-v0",
}


POLICY_IDS = {"scripted": 0, "random": 1, "scripted_noisy": 2, "onnx": 3}


def make_policy(task, kind, env, rng):
    if callable(kind):
        return kind
    if kind == "random":
        return lambda u, obs: env.action_space.sample()
    script = SCRIPTS[task]()
    if kind == "scripted":
        return script
    if kind == "scripted_noisy":  # scripted + N(0, 0.3) noise, clipped

        def pol(u, obs):
            a = script(u, obs)
            return np.clip(a + rng.normal(0.0, 0.3, a.shape), -1, 1).astype(np.float32)

        return pol
    raise ValueError(kind)


def obj_pos(u):
    return u._utils.get_site_xpos(u.model, u.data, "obj_site").copy()


def run_episode(env, task, kind, seed, rng, rec=None, ep_id=0):
    """One episode of ``kind`` (a name, or ``pol(u, obs)`` for an ONNX policy), rows appended to ``rec``."""
    u = env.unwrapped
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    pol = make_policy(task, kind, env, rng)
    qadr = u.model.jnt_qposadr[u.model.joint("obj_joint").id]
    t = 0
    while True:
        a = np.asarray(pol(u, obs), dtype=np.float32)
        if rec is not None:
            pre = dict(
                seed_qpos=u.data.qpos.copy(),
                seed_qvel=u.data.qvel.copy(),
                seed_ctrl=u.data.ctrl.copy(),
                seed_qacc_warmstart=u.data.qacc_warmstart.copy(),
                seed_ee_pos=u.get_ee_position().copy(),
                object_pos=obj_pos(u),
                obs=obs["observation"].copy(),
                goal=u.goal.copy(),
            )
        nobs, r, term, trunc, info = env.step(a)
        t += 1
        if rec is not None:
            pre.update(
                action=a.astype(np.float64),
                target=u.data.mocap_pos[0].copy(),
                mocap_quat=u.data.mocap_quat[0].copy(),
                next_ctrl=u.data.ctrl.copy(),
                next_qpos=u.data.qpos.copy(),
                next_qvel=u.data.qvel.copy(),
                next_object_pos=obj_pos(u),
                next_object_quat=u.data.qpos[qadr + 3 : qadr + 7].copy(),
                next_ee_pos=u.get_ee_position().copy(),
                next_obs=nobs["observation"].copy(),
                reward=float(r),
                terminated=float(term),
                truncated=float(trunc),
                episode=ep_id,
                t=t - 1,
                policy=POLICY_IDS["onnx" if callable(kind) else kind],
            )
            for k, v in pre.items():
                rec.setdefault(k, []).append(v)
        obs = nobs
        if term or trunc:
            return bool(info["is_success"]), t


def save(rec, path):
    arrs = {}
    for k, v in rec.items():
        dt = np.int64 if k in ("episode", "t", "policy") else np.float64
        arrs[k] = np.asarray(v, dtype=dt)
    np.savez_compressed(path, **arrs)
    return arrs


def record_policy(out, path, task, episodes, seed, name=None):
    """``episodes`` deterministic episodes of the ONNX policy at ``path`` in ``task``'s env, saved under ``out``."""
    env = gym.make(TASKS[task])
    from report_env_eval import onnx_policy  # this directory's (needs onnxruntime)

    act = onnx_policy(path)
    pol = lambda u, obs: act(obs)  # run_episode's policy signature
    rec, wins, lengths = {}, 0, []
    for i in range(episodes):
        s, n = run_episode(env, task, pol, seed + i, None, rec, i)
        wins += s
        lengths.append(n)
    env.close()
    stem = os.path.splitext(os.path.basename(path))[0]
    file = os.path.join(out, name or f"franka_{task}_{stem}_transitions.npz")
    arrs = save(rec, file)
    print(
        json.dumps(
            dict(
                file=file,
                env_id=TASKS[task],
                policy=path,
                episodes=episodes,
                seeds=f"{seed}-{seed + episodes - 1}",
                transitions=len(arrs["action"]),
                success=wins / episodes,
                mean_length=float(np.mean(lengths)),
                mujoco=mujoco.__version__,
            )
        )
    )


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", nargs="?", default=".")
    p.add_argument("--policy", default=None, help="record episodes of this ONNX policy (nothing else)")
    p.add_argument("--task", choices=sorted(TASKS), default="slide")
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--name", default=None, help="the policy recording's file name")
    a = p.parse_args(argv)
    if a.policy:
        return record_policy(a.out, a.policy, a.task, a.episodes, a.seed, a.name)
    out = a.out
    figures = {
        "note": "100 episodes each; success = env terminated (is_success) before the "
        "50-step TimeLimit; length = steps taken (50 if never successful)"
    }
    for task, eid in TASKS.items():
        env = gym.make(eid)
        rng = np.random.default_rng(12345)
        # (a) transitions: 30 scripted (seeds 0-29), 30 scripted_noisy (seeds 100-129),
        # 30 random (seeds 200-229)
        rec = {}
        ep = 0
        for kind, base in (("scripted", 0), ("scripted_noisy", 100), ("random", 200)):
            for i in range(30):
                run_episode(env, task, kind, base + i, rng, rec, ep)
                ep += 1
        arrs = save(rec, os.path.join(out, f"franka_{task}_transitions.npz"))
        print(task, "transitions", len(arrs["action"]))
        # (b) figures: scripted seeds 1000-1099, random seeds 2000-2099
        figures[task] = {}
        for kind, base in (("scripted", 1000), ("random", 2000)):
            succ, lens = [], []
            for i in range(100):
                s, n = run_episode(env, task, kind, base + i, rng)
                succ.append(s)
                lens.append(n)
            figures[task][kind] = dict(
                success_rate=float(np.mean(succ)),
                mean_episode_length=float(np.mean(lens)),
                episodes=100,
                seeds=f"{base}-{base + 99}",
            )
            print(task, kind, figures[task][kind])
        env.close()
    figures["versions"] = dict(mujoco=mujoco.__version__, gymnasium=gym.__version__, numpy=np.__version__)
    with open(os.path.join(out, "slide_pick_and_place_figures.json"), "w") as f:
        json.dump(figures, f, indent=2)


if __name__ == "__main__":
    main()
