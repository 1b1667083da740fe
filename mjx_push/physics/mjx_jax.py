"""MJX's JAX implementation as the physics of a control step (``env.backend=mjx``): a ``lax.fori_loop`` of
``n_substeps`` ``mjx.step`` calls, traced into the program that calls it."""

from __future__ import annotations

import jax
import mujoco

from mjx_push.physics.quiet import mjx


class JaxPhysics:
    """``n_substeps`` MJX (``impl='jax'``) steps of ``model`` per call, for one env's Data (vmap batches it)."""

    def __init__(self, model: mujoco.MjModel, n_substeps: int):
        self.model = mjx.put_model(model, impl="jax")
        self.n_substeps = int(n_substeps)

    def __call__(self, data):
        return jax.lax.fori_loop(0, self.n_substeps, lambda _, d: mjx.step(self.model, d), data)
