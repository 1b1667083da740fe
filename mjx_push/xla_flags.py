"""The CPU XLA flag MJX needs (``--xla_cpu_use_fusion_emitters=false``: XLA's CPU fusion emitters slow MJX's
kinematics down), appended to ``XLA_FLAGS`` without overriding a flag the user set. This module sets it when it is
imported, which ``import mjx_push`` (any of its modules) does first: the one place the flag is set. Where JAX had
already started on the CPU without it, the import warns once instead."""

from __future__ import annotations

import os

CPU_FLAGS = ("--xla_cpu_use_fusion_emitters=false",)
# XLA aborts on a flag it does not know, and jaxlib 0.11 has dropped this one: only older jaxlibs get it.
FLAG_JAXLIB_MAX = (0, 11)


def supported() -> bool:
    """True if the installed jaxlib knows the product's CPU flags (jaxlib < 0.11)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = tuple(int(p) for p in version("jaxlib").split(".")[:2])
    except (PackageNotFoundError, ValueError):
        return False
    return v < FLAG_JAXLIB_MAX


def configure() -> str:
    """Append the product's flags (those whose name the user has not set) to ``XLA_FLAGS``; return the value.
    RuntimeError if a JAX backend is already initialised: the flag would silently do nothing."""
    current = os.environ.get("XLA_FLAGS", "")
    if not supported():
        return current
    names = {f.split("=")[0] for f in current.split()}
    extra = [f for f in CPU_FLAGS if f.split("=")[0] not in names]
    if extra:
        if _backends_initialised():
            raise RuntimeError(
                "mjx_push.xla_flags.configure() must run before JAX initialises its "
                f"backends; add {' '.join(extra)} to XLA_FLAGS yourself or call it earlier."
            )
        os.environ["XLA_FLAGS"] = " ".join([current, *extra]).strip()
    return os.environ.get("XLA_FLAGS", "")


LATE_WARNING = (
    "mjx_push: JAX started on the CPU before mjx_push was imported, without {flags} in XLA_FLAGS; "
    "MJX then runs 20-1,500x slower on the CPU. Import mjx_push before any JAX computation, or start "
    "Python with XLA_FLAGS='{flags}'."
)


def configure_on_import() -> bool:
    """What ``import mjx_push`` runs: ``configure``, or one warning where JAX already runs on the CPU without the
    flags. Returns whether the flags are in effect."""
    if not supported():
        return False
    try:
        configure()
    except RuntimeError:
        import warnings

        import jax

        if jax.default_backend() == "cpu" and not in_effect():
            warnings.warn(LATE_WARNING.format(flags=" ".join(CPU_FLAGS)), RuntimeWarning, stacklevel=3)
        return False
    return in_effect()


def in_effect() -> bool:
    """True if every product flag is present in ``XLA_FLAGS`` (always False where unsupported)."""
    names = set(os.environ.get("XLA_FLAGS", "").split())
    return all(f in names for f in CPU_FLAGS)


def _backends_initialised() -> bool:
    import sys

    if "jax" not in sys.modules:
        return False
    try:
        from jax._src import xla_bridge

        return bool(getattr(xla_bridge, "_backends", {}))
    except Exception:  # pragma: no cover - private API moved
        return False


IN_EFFECT = configure_on_import()  # at import: before anything of mjx_push imports JAX
