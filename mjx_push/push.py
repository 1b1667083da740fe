"""FrankaPush: push a 4 cm, 1 kg cube to a goal on the floor (the report's ``FrankaPushSparse-v0``)."""

from __future__ import annotations

from mjx_push.franka import XY_HIGH, XY_LOW, FrankaEnv
from mjx_push.scene import CUBE_HALF_SIZE, TaskSpec

OBJECT_Z = CUBE_HALF_SIZE
PUSH = TaskSpec("push", "box", (CUBE_HALF_SIZE,) * 3, OBJECT_Z, 1.0, 1.0, tuple(XY_LOW), tuple(XY_HIGH))


class PushEnv(FrankaEnv):
    """FrankaPush (observation 18, action 3)."""

    task = PUSH
