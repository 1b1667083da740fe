"""Environment configuration: one frozen dataclass, validated at construction."""

from __future__ import annotations

import dataclasses
from typing import Optional

TASKS = ("push", "slide", "pick_and_place", "point")
REWARD_TYPES = ("sparse", "dense")
DYNAMICS = ("report", "fast")
BACKENDS = ("mjx", "mujoco")


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    task: str = "push"  # which task: push (FrankaPush) | slide (FrankaSlide) | pick_and_place (FrankaPickAndPlace) | point (2-D point reach, for tests)
    reward_type: str = "sparse"  # sparse (0 / -1) | dense (-distance)
    distance_threshold: float = 0.05  # success radius, m
    episode_length: int = 50  # control steps per episode
    terminate_on_success: bool = True  # end the episode when the goal is reached
    action_scale: float = 0.05  # m of mocap displacement per unit action (push)
    # Physics of the Franka tasks (docs/ENV.md measures each choice against the report env).
    dynamics: Optional[str] = None  # report (servo-held arm, 40 x 0.008 s per control step; push's default) |
    #                                 fast (gravity-compensated arm, 4 x 0.01 s; slide's and pick_and_place's);
    #                                 null = the task's own
    timestep: Optional[float] = None  # physics step, s; null = the dynamics' own (report 0.008, fast 0.01)
    n_substeps: Optional[int] = None  # physics steps per control step (control period = timestep x n_substeps);
    #                                   null = the dynamics' own (report 40, fast 4)
    solver_iterations: int = 4  # Newton solver iterations per physics step
    ls_iterations: int = 6  # line-search iterations per Newton iteration
    backend: str = "mjx"  # physics engine of the Franka tasks: mjx (MJX, any device) | mujoco (MuJoCo C on host
    #                      threads through a callback; CPU only; docs/ENV.md)

    def __post_init__(self):
        validate_env_config(self)


def _fail(field: str, value, allowed: str):
    raise ValueError(f"env.{field}={value!r} is not allowed; {allowed}")


def validate_env_config(cfg: EnvConfig) -> None:
    """Raise ValueError naming the field, its value and what is allowed."""
    if cfg.task not in TASKS:
        _fail("task", cfg.task, f"choose one of {TASKS}")
    if cfg.reward_type not in REWARD_TYPES:
        _fail("reward_type", cfg.reward_type, f"choose one of {REWARD_TYPES}")
    if not (isinstance(cfg.distance_threshold, (int, float)) and cfg.distance_threshold > 0):
        _fail("distance_threshold", cfg.distance_threshold, "it must be a number > 0 (metres)")
    if not (isinstance(cfg.episode_length, int) and cfg.episode_length >= 1):
        _fail("episode_length", cfg.episode_length, "it must be an integer >= 1")
    if not isinstance(cfg.terminate_on_success, bool):
        _fail("terminate_on_success", cfg.terminate_on_success, "it must be true or false")
    if not (isinstance(cfg.action_scale, (int, float)) and cfg.action_scale > 0):
        _fail("action_scale", cfg.action_scale, "it must be a number > 0 (metres)")
    if cfg.dynamics is not None and cfg.dynamics not in DYNAMICS:
        _fail("dynamics", cfg.dynamics, f"choose one of {DYNAMICS} or null (the task's own)")
    if cfg.timestep is not None and not (
        isinstance(cfg.timestep, (int, float)) and not isinstance(cfg.timestep, bool) and 0 < cfg.timestep <= 0.02
    ):
        _fail("timestep", cfg.timestep, "it must be a number in (0, 0.02] (seconds) or null (the dynamics' own)")
    if cfg.n_substeps is not None and not (
        isinstance(cfg.n_substeps, int) and not isinstance(cfg.n_substeps, bool) and cfg.n_substeps >= 1
    ):
        _fail("n_substeps", cfg.n_substeps, "it must be an integer >= 1 or null (the dynamics' own)")
    if not (isinstance(cfg.solver_iterations, int) and cfg.solver_iterations >= 1):
        _fail("solver_iterations", cfg.solver_iterations, "it must be an integer >= 1")
    if not (isinstance(cfg.ls_iterations, int) and cfg.ls_iterations >= 1):
        _fail("ls_iterations", cfg.ls_iterations, "it must be an integer >= 1")
    if cfg.backend not in BACKENDS:
        _fail("backend", cfg.backend, f"choose one of {BACKENDS}")
