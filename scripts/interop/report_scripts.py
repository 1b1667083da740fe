"""The scripted slide and pick-and-place policies the report env's figures were recorded with
(``record_report_env.py``), numpy only, so that they also run in this package's envs
(``scripted_in_mjx_push.py``): each takes the env's observation dict and returns the action."""

import numpy as np

STEP = 0.05  # env action scale (panda_env.py:169)
CYL_R = 0.03  # slide cylinder radius (slide.xml:36)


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
