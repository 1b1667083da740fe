"""FrankaPush: push a 4 cm, 1 kg cube to a goal on the floor (the report's ``FrankaPushSparse-v0``)."""

from __future__ import annotations

from mjx_push.tasks.franka import XY_HIGH, XY_LOW, FrankaEnv
from mjx_push.tasks.scene import CUBE_HALF_SIZE, TaskSpec

OBJECT_Z = CUBE_HALF_SIZE
PUSH = TaskSpec(
    name="push",
    object_type="box",
    object_size=(CUBE_HALF_SIZE,) * 3,
    object_z=OBJECT_Z,
    floor_friction=1.0,
    finger_friction=1.0,
    goal_xy_low=tuple(XY_LOW),
    goal_xy_high=tuple(XY_HIGH),
)


class PushEnv(FrankaEnv):
    """FrankaPush (observation 18, action 3)."""

    task = PUSH
