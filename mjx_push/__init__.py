"""mjx_push: goal-conditioned manipulation tasks on MJX, batched and jitted."""

__version__ = "0.1.0"  # the project's one version (pyproject.toml reads it from here)

from mjx_push import xla_flags  # noqa: F401, I001  (first: sets the CPU XLA flag before anything imports JAX)
from mjx_push.config import EnvConfig  # no JAX: a config error is told before JAX loads
from mjx_push.interop import registration as _registration  # Gymnasium ids; no JAX either

_registration.register_envs()

# imported on first use (PEP 562): `import mjx_push` and its config cost no JAX import
_LAZY = {"compute_reward": "goals", "goal_distance": "goals", "is_success": "goals", "EnvState": "types"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"mjx_push.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'mjx_push' has no attribute {name!r}")


def make_env(cfg: EnvConfig):
    """The single-instance pure env of ``cfg.task`` (``mjx_push.tasks.TASKS`` names each task's class)."""
    from mjx_push.tasks import env_class

    return env_class(cfg.task)(cfg)


__all__ = ["EnvConfig", "EnvState", "compute_reward", "goal_distance", "is_success", "make_env"]
