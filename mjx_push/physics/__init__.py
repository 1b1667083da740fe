"""The engines that step a Franka task's control period (docs/ENV.md, "Engines"): MJX's JAX implementation
(``mjx_jax``), MJX's Warp implementation (``mjx_warp``) and MuJoCo C on host threads (``mujoco_c``). Each is a
callable ``(mjx.Data) -> (mjx.Data after n_substeps physics steps, overflow)`` for one env's Data (vmap batches
it); ``overflow`` is True where the engine could not hold the step's contacts or constraint rows."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco


def resolve_backend(backend: str) -> str:
    """The engine ``env.backend`` names. ``auto``: mujoco where JAX runs on the CPU, warp on an NVIDIA GPU where
    MJX's Warp implementation imports, else mjx (the fastest there is on each, docs/BENCHMARKS.md)."""
    if backend != "auto":
        return backend
    platform = jax.default_backend()
    if platform == "cpu":
        return "mujoco"
    from mjx_push.physics.mjx_warp import available

    return "warp" if platform == "gpu" and available() else "mjx"


def make_engine(backend: str, model: mujoco.MjModel, n_substeps: int, **options):
    """The jitted engine ``backend`` (resolved: mjx | warp | mujoco) of ``model``; ``options`` go to its class."""
    if backend == "mujoco":
        from mjx_push.physics.mujoco_c import CPhysics

        return jax.jit(_no_overflow(CPhysics(model, n_substeps, **options)))
    if backend == "warp":
        from mjx_push.physics.mjx_warp import WarpPhysics

        return jax.jit(WarpPhysics(model, n_substeps, **options))
    from mjx_push.physics.mjx_jax import JaxPhysics

    return jax.jit(_no_overflow(JaxPhysics(model, n_substeps, **options)))


def _no_overflow(physics):
    """An engine that always holds the step: ``physics(data)`` with overflow False."""
    return lambda data: (physics(data), jnp.bool_(False))


def start_kernel_build(backend: str, model: mujoco.MjModel | None):
    """For ``env.backend`` warp: Warp's kernels for ``model`` building on the first JAX device while the programs
    compile (``mjx_warp.KernelBuild``; its ``wait()`` before the first program runs); None for every other engine."""
    if backend != "warp" or model is None:
        return None
    from mjx_push.physics.mjx_warp import KernelBuild, available, warp_device

    return KernelBuild(model, warp_device(jax.devices()[0])) if available() else None
