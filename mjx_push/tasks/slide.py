"""FrankaSlide: strike a 6 cm puck over a low-friction floor to a goal beyond the arm's reach (fast dynamics)."""

from __future__ import annotations

from mjx_push.tasks.franka import FrankaEnv
from mjx_push.tasks.scene import REACH_R_MAX, REACH_Z_MAX, TaskSpec

SLIDE = TaskSpec(
    name="slide",
    object_type="cylinder",
    object_size=(0.03, 0.03),
    object_z=0.03,
    floor_friction=0.04,
    finger_friction=1.0,
    goal_xy_low=(0.85, -0.15),
    goal_xy_high=(1.15, 0.15),
    elliptic_cone=True,
    reach_r_max=REACH_R_MAX,
    reach_z_max=REACH_Z_MAX,
    dynamics="fast",
)


class SlideEnv(FrankaEnv):
    """FrankaSlide (observation 18, action 3)."""

    task = SLIDE
