"""Record reference transitions and episode figures from the original
panda_mujoco_gym FrankaSlide / FrankaPickAndPlace envs (sparse reward, v0).

Run (in a venv of the report env's own versions, mjx_push/reference/README.md):
    PYTHONPATH=<panda_mujoco_gym checkout> python scripts/interop/record_report_env.py [OUT_DIR]
Outputs (in OUT_DIR, default the current directory): franka_slide_transitions.npz,
franka_pick_and_place_transitions.npz, slide_pick_and_place_figures.json
"""

import json
import os
import sys

import gymnasium as gym
import mujoco
import numpy as np
import panda_mujoco_gym  # noqa: F401  (registers the Franka* ids)

OUT = sys.argv[1] if len(sys.argv) > 1 else "."
STEP = 0.05  # env action scale (panda_env.py:169)
CYL_R = 0.03  # slide cylinder radius (slide.xml:36)

TASKS = {
    "slide": "FrankaSlideSparse-v0",
    "pick_and_place": "FrankaPickAndPlaceSparse-v0",
}


def to_action(desired, ee):
    """Action that moves the mocap target to `desired` (clipped to [-1, 1])."""
    return np.clip((desired - ee) / STEP, -1.0, 1.0)


# Strike calibration for SlideScript: slide distance (m) of the cylinder after one step of
# action m*d from 3 cm behind its surface at ee z=0.025 (median over reset seeds 1-3,
# measured by hand with this env before recording).
STRIKE_M = np.array([0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.70, 0.80, 0.90, 1.00])
STRIKE_D = np.array([0.015, 0.025, 0.040, 0.062, 0.090, 0.126, 0.215, 0.330, 0.465, 0.600])


class SlideScript:
    """Strike policy (block_gripper: action is 3-D).  d = unit xy vector object->goal.
    0: go to the pre-strike point 3 cm behind the cylinder surface along -d, at ee z=0.10;
    1: descend there to ee z=0.025 (until ee z < 0.035);
    2: strike: one step of action m*d, m = interp(|goal-object|_xy, STRIKE_D, STRIKE_M);
    3: hold (zero action) until the object moves < 2 mm in a step, then back to 0."""

    def __init__(self):
        self.phase = 0
        self.last_obj = None

    def __call__(self, u, obs):
        ee = obs["observation"][0:3]
        obj = obs["achieved_goal"]
        goal = obs["desired_goal"]
        dxy = goal[:2] - obj[:2]
        dist = np.linalg.norm(dxy)
        d = dxy / max(dist, 1e-6)
        a = np.zeros(3)
        if self.phase == 3:
            if np.linalg.norm(obj - self.last_obj) < 0.002:
                self.phase = 0
            self.last_obj = obj.copy()
            if self.phase == 3:
                return a.astype(np.float32)
        pre = obj[:2] - d * (CYL_R + 0.03)
        if self.phase == 0:
            a = to_action(np.array([pre[0], pre[1], 0.10]), ee)
            if np.linalg.norm(ee[:2] - pre) < 0.01:  # xy within 1 cm
                self.phase = 1
        elif self.phase == 1:
            a = to_action(np.array([pre[0], pre[1], 0.025]), ee)
            if ee[2] < 0.035:
                self.phase = 2
        elif self.phase == 2:
            m = float(np.interp(dist, STRIKE_D, STRIKE_M))
            a = np.array([m * d[0], m * d[1], 0.0])
            self.phase = 3
            self.last_obj = obj.copy()
        return a.astype(np.float32)


class PickScript:
    """0: open (a3=+1), go 10 cm above the object; 1: open, descend to ee z = object z;
    2: close (a3=-1) for 3 steps holding position; 3: closed, move straight to the goal.
    If the object is > 3 cm from the ee in phase 3, go back to 0."""

    def __init__(self):
        self.phase = 0
        self.count = 0

    def __call__(self, u, obs):
        ee = obs["observation"][0:3]
        obj = obs["achieved_goal"]
        goal = obs["desired_goal"]
        grip = 1.0
        if self.phase == 0:
            des = obj + np.array([0.0, 0.0, 0.10])
            if np.linalg.norm(ee[:2] - obj[:2]) < 0.01 and abs(ee[2] - des[2]) < 0.02:
                self.phase = 1
        if self.phase == 1:
            des = obj.copy()
            if np.linalg.norm(ee - obj) < 0.01:
                self.phase = 2
                self.count = 0
        if self.phase == 2:
            des = obj.copy()
            grip = -1.0
            self.count += 1
            if self.count > 3:
                self.phase = 3
        if self.phase == 3:
            grip = -1.0
            des = goal.copy()
            if np.linalg.norm(ee - obj) > 0.03:
                self.phase = 0
                grip = 1.0
                des = obj + np.array([0.0, 0.0, 0.10])
        a = np.zeros(4, dtype=np.float32)
        a[:3] = to_action(des, ee)
        a[3] = grip
        return a


SCRIPTS = {"slide": SlideScript, "pick_and_place": PickScript}


def make_policy(task, kind, env, rng):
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
                policy={"scripted": 0, "random": 1, "scripted_noisy": 2}[kind],
            )
            for k, v in pre.items():
                rec.setdefault(k, []).append(v)
        obs = nobs
        if term or trunc:
            return bool(info["is_success"]), t


def main():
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
        arrs = {}
        for k, v in rec.items():
            dt = np.int64 if k in ("episode", "t", "policy") else np.float64
            arrs[k] = np.asarray(v, dtype=dt)
        np.savez_compressed(os.path.join(OUT, f"franka_{task}_transitions.npz"), **arrs)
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
    with open(os.path.join(OUT, "slide_pick_and_place_figures.json"), "w") as f:
        json.dump(figures, f, indent=2)


if __name__ == "__main__":
    main()
