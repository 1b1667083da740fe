"""mjx_push: goal-conditioned manipulation tasks on MJX, batched and jitted."""

import contextlib as _contextlib
import io as _io

from mjx_push import xla_flags as _xla_flags

_xla_flags.configure_on_import()  # before anything below imports JAX (the CPU flag, see xla_flags)


def _import_mjx_quietly() -> None:
    """Import mujoco.mjx once, without the two lines it prints on every start when the optional
    MuJoCo Warp backend is not installed ("Failed to import warp: ..."; the env uses MJX's JAX
    implementation, which needs neither). Anything else it prints is passed on."""
    out = _io.StringIO()
    with _contextlib.redirect_stdout(out):
        import mujoco.mjx  # noqa: F401
    for line in out.getvalue().splitlines():
        if not line.startswith(("Failed to import warp:", "Failed to import mujoco_warp:")):
            print(line)


_import_mjx_quietly()

from mjx_push.config import EnvConfig
from mjx_push.goals import compute_reward, goal_distance, is_success
from mjx_push.types import EnvState


def make_env(cfg: EnvConfig):
    """Build the single-instance pure env for ``cfg.task``."""
    if cfg.task == "push":
        from mjx_push.push import PushEnv

        return PushEnv(cfg)
    if cfg.task == "slide":
        from mjx_push.push import SlideEnv

        return SlideEnv(cfg)
    if cfg.task == "pick_and_place":
        from mjx_push.push import PickAndPlaceEnv

        return PickAndPlaceEnv(cfg)
    if cfg.task == "point":
        from mjx_push.point import PointReach

        return PointReach(cfg)
    from mjx_push.config import TASKS

    raise ValueError(f"env.task={cfg.task!r} is not allowed; choose one of {TASKS}")


__all__ = ["EnvConfig", "EnvState", "compute_reward", "goal_distance", "is_success", "make_env"]
