"""XLA flags the product needs, set before JAX initialises its backends.

MJX's kinematics hit a pathology in XLA's CPU fusion emitters: a depth-8 hinge
chain goes from 0.55 ms to 10 ms per step at batch 1 and from 0.7 ms to 1.1 s at
batch 16 (measured, see docs/BENCHMARKS.md). `--xla_cpu_use_fusion_emitters=false`
removes the cliff. The flag only concerns the CPU backend. XLA aborts on flags it does not know,
and jaxlib 0.11 no longer has this one, so it is added only for jaxlib < 0.11 (see ``supported``).

Importing ``mjx_push`` does it (:func:`configure_on_import`): anyone who imports the package
before JAX's first computation gets the flag without calling anything; where JAX already runs on
the CPU without it, one warning says what to do. :func:`configure` does the same explicitly and
raises instead of warning. Both append to whatever the user already put into ``XLA_FLAGS`` and
never override a value the user set.
"""

from __future__ import annotations

import os

CPU_FLAGS = ("--xla_cpu_use_fusion_emitters=false",)
# XLA aborts the process on a flag it does not know. jaxlib 0.11 (the GPU image's) has dropped
# this one, so it is only added for the jaxlib versions known to have it (and the pathology).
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
    """Append the product's XLA flags to ``XLA_FLAGS``; return the new value.

    A flag whose name the user already set (with any value) is left alone.
    Raises RuntimeError if a JAX backend is already initialised, because then
    the flag would silently have no effect.
    """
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
    """What ``import mjx_push`` runs: add the flags if JAX has not started; if it has, on the CPU and
    without them, warn once. Returns whether the flags are in effect (False where unsupported)."""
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
