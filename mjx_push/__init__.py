"""mjx_push: goal-conditioned manipulation tasks on MJX, batched and jitted."""

__version__ = "0.1.0"  # the project's one version (pyproject.toml reads it from here)

from mjx_push import xla_flags as _xla_flags

_xla_flags.configure_on_import()  # before anything below imports JAX (the CPU flag, see xla_flags)

from mjx_push import registration as _registration  # noqa: E402  (Gymnasium ids; no JAX either)
from mjx_push.config import EnvConfig  # noqa: E402  (no JAX: a config error is told before JAX loads)

_registration.register_envs()

# imported on first use (PEP 562): `import mjx_push` and its config cost no JAX import
_LAZY = {"compute_reward": "goals", "goal_distance": "goals", "is_success": "goals", "EnvState": "types"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"mjx_push.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'mjx_push' has no attribute {name!r}")


def make_env(cfg: EnvConfig):
    """Build the single-instance pure env for ``cfg.task``."""
    if cfg.task == "push":
        from mjx_push.push import PushEnv

        return PushEnv(cfg)
    if cfg.task == "slide":
        from mjx_push.slide import SlideEnv

        return SlideEnv(cfg)
    if cfg.task == "pick_and_place":
        from mjx_push.pick_and_place import PickAndPlaceEnv

        return PickAndPlaceEnv(cfg)
    if cfg.task == "point":
        from mjx_push.point import PointReach

        return PointReach(cfg)
    from mjx_push.config import TASKS

    raise ValueError(f"env.task={cfg.task!r} is not allowed; choose one of {TASKS}")


__all__ = ["EnvConfig", "EnvState", "compute_reward", "goal_distance", "is_success", "make_env"]
