"""The env's settings: one frozen dataclass of declared fields (``fieldcheck``), checked when made."""

from __future__ import annotations

import dataclasses
from typing import Optional

from fieldcheck import Section, setting
from mjx_push.tasks import DEFAULT as _DEFAULT
from mjx_push.tasks import TASKS as _REGISTRY

TASKS = tuple(_REGISTRY)  # the registry's names (mjx_push.tasks)
REWARD_TYPES = ("sparse", "dense")
DYNAMICS = ("report", "fast")
BACKENDS = ("auto", "mjx", "warp", "mujoco")


@dataclasses.dataclass(frozen=True)
class EnvConfig(Section):
    task: str = setting(_DEFAULT, " | ".join(f"{t.name} ({t.title})" for t in _REGISTRY.values()), choices=TASKS)
    reward_type: str = setting("sparse", "sparse (0 / -1) | dense (-distance)", choices=REWARD_TYPES)
    distance_threshold: float = setting(0.05, "success radius, m", gt=0)
    episode_length: int = setting(50, "control steps per episode", ge=1)
    terminate_on_success: bool = setting(True, "end the episode when the goal is reached")
    action_scale: float = setting(0.05, "m of mocap displacement per unit action", gt=0)
    dynamics: Optional[str] = setting(
        None,
        "report (servo-held arm: push 40 x 0.008 s per control step, slide 250 x 0.002 s, "
        "pick_and_place 80 x 0.004 s; every task's default) | fast (gravity-compensated arm, 4 x 0.01 s); "
        "null = the task's own (docs/ENV.md)",
        choices=DYNAMICS,
    )
    timestep: Optional[float] = setting(None, "physics step, s; null = the task's own", gt=0, le=0.02)
    n_substeps: Optional[int] = setting(None, "physics steps per control step; null = the task's own", ge=1)
    solver_iterations: int = setting(4, "Newton solver iterations per physics step", ge=1)
    ls_iterations: int = setting(6, "line-search iterations per Newton iteration", ge=1)
    backend: str = setting(
        "auto",
        "physics engine of the Franka tasks: mjx (MJX's JAX implementation, any device) | "
        "warp (MJX's Warp implementation, NVIDIA GPU or CPU; needs warp-lang) | mujoco (MuJoCo C on "
        "host threads, CPU only) | auto (mujoco where JAX runs on the CPU, warp on a GPU where "
        "warp-lang imports, else mjx)",
        choices=BACKENDS,
    )
