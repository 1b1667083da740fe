"""The tasks (one module each, on the ``FrankaEnv`` base of ``franka``) and the one registry every name of a task
comes from: ``make_env``, ``EnvConfig.task``'s choices and default, the Gymnasium ids, Brax's names, plot titles,
and what each task can do (physics engines, rendering, a scripted policy). Imports no
JAX: a task's module is imported when its env is made."""

from __future__ import annotations

import dataclasses
import importlib


@dataclasses.dataclass(frozen=True, kw_only=True)
class Task:
    name: str  # env.task
    title: str  # FrankaPush: plot titles, and the Gymnasium ids without "Franka" (mjx_push/FrankaPushSparse-v0)
    env: str  # "module:Class" of the single-instance env
    gymnasium: bool  # registered as Gymnasium ids (the report env's tasks)
    brax_name: str  # its name in Brax's registry (import mjx_push.brax_env)
    physics: bool = True  # stepped by a MuJoCo engine (env.backend); the point task is its own closed-form step
    render: bool = False  # it renders (mjx_push.render.renderer): videos and Gymnasium's rgb_array
    scripted: str | None = None  # "module:function" of its scripted policy (the fidelity yardstick), if it has one


TASKS = {
    t.name: t
    for t in (
        Task(name="push", title="FrankaPush", env="mjx_push.tasks.push:PushEnv", gymnasium=True,
             brax_name="mjx_push_franka_push", render=True, scripted="mjx_push.tools.scripted:scripted_push"),
        Task(name="slide", title="FrankaSlide", env="mjx_push.tasks.slide:SlideEnv", gymnasium=True,
             brax_name="mjx_push_franka_slide", render=True),
        Task(name="pick_and_place", title="FrankaPickAndPlace", env="mjx_push.tasks.pick_and_place:PickAndPlaceEnv",
             gymnasium=True, brax_name="mjx_push_franka_pick_and_place", render=True),
        Task(name="point", title="PointReach", env="mjx_push.tasks.point:PointReach", gymnasium=False,
             brax_name="mjx_push_point", physics=False, render=True),
    )
}  # fmt: skip
DEFAULT = "push"  # env.task's default: the report's task


def rendered() -> tuple:
    """The names of the tasks that render."""
    return tuple(n for n, t in TASKS.items() if t.render)


def check_renders(task: str) -> None:
    """ValueError naming the tasks that render, unless ``task`` is one of them."""
    if not TASKS[task].render:
        raise ValueError(f"env.task={task!r} cannot be rendered; the tasks that render: {rendered()}")


def env_class(name: str):
    """The env class of task ``name`` (its module imported now)."""
    module, cls = TASKS[name].env.split(":")
    return getattr(importlib.import_module(module), cls)
