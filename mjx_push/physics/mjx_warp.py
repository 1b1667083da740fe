"""MJX's Warp implementation as the physics of a control step (``env.backend=warp``; docs/ENV.md, "Engines").

``WarpPhysics(model, n_substeps)(data)`` has ``CPhysics``'s contract and returns ``(data, overflow)``: the env's
``STATE_IN`` go into a Warp ``mjx.Data`` made inside the traced step, ``n_substeps`` ``mjx.step`` calls on the Warp
model run, and ``CURRENT`` (``mjx_push.physics.contract``) comes back into the env's (JAX-layout) Data; every other
field keeps its input value. MuJoCo Warp steps all worlds of a batch together and keeps one contact array for all
of them, so the step counts the worlds of every ``vmap`` around it (``jax.custom_batching``) and sizes that array
for them: the scene's most contacts per world (MJX's collision functions' own bound, ``capacity``) times the
worlds. ``overflow`` is True for a world whose contacts or constraint rows did not fit (MuJoCo Warp's overflow
bits): its step is not the model's physics."""

from __future__ import annotations

import threading
import time

import jax
import jax.numpy as jnp
import mujoco

from mjx_push.physics.contract import CURRENT, STATE_IN
from mjx_push.physics.quiet import mjx

# MuJoCo Warp's overflow bits that mean dropped contacts or constraints (mujoco_warp OverflowType: NEFC, NJMAX_NNZ,
# BROADPHASE, NARROWPHASE, CCD, EPA_HORIZON); ITERATIONS / LS_ITERATIONS only say the solver used all its iterations,
# as MuJoCo C's solver does at the same settings.
CAPACITY_BITS = (1 << 0) | (1 << 1) | (1 << 2) | (1 << 3) | (1 << 4) | (1 << 8)


def available() -> bool:
    """True where MJX's Warp implementation imports (the ``warp-lang`` package)."""
    from mujoco.mjx import warp as mjx_warp

    return bool(mjx_warp.WARP_INSTALLED) and mjx_warp.mujoco_warp is not None


def capacity(m: mujoco.MjModel) -> tuple[int, int]:
    """(contacts, constraint rows) one world can need: the sizes MJX's JAX implementation allocates for ``m``,
    which hold every contact its collision functions can make for the scene's pairs, and every row for them."""
    d = mjx.make_data(m, impl="jax")
    return int(d._impl.contact.dist.shape[0]), int(d._impl.efc_J.shape[0])


def build_kernels(model: mujoco.MjModel, device: str) -> None:
    """Build (or load from Warp's kernel cache) the Warp kernels a step of ``model`` runs on Warp device ``device``
    (``cuda:0``, ``cpu``), by stepping one world with MuJoCo Warp directly: the same modules the traced step loads
    at its first call, where it builds them one after another inside the first program that runs."""
    import warp as wp
    from mujoco.mjx.warp import mujoco_warp as mjw

    contacts, rows = capacity(model)
    with wp.ScopedDevice(device):
        m = mjw.put_model(model)
        if hasattr(m.opt, "warn_overflow"):
            m.opt.warn_overflow = 0  # as WarpPhysics runs it
        d = mjw.make_data(model, nworld=1, naconmax=contacts, njmax=rows)
        mjw.step(m, d)
        wp.synchronize_device(device)


class KernelBuild:
    """``build_kernels`` in a daemon thread, started before the run's programs compile (XLA's compiler and Warp's
    run side by side); ``wait()`` before the first of them runs, so no module is built by two threads at once. A
    failed build is left to the traced step, which builds what it needs itself."""

    def __init__(self, model: mujoco.MjModel, device: str):
        self.error: BaseException | None = None
        self.seconds: float | None = None  # the build's, once it ended
        self._thread = threading.Thread(target=self._run, args=(model, device), daemon=True, name="warp-kernels")
        self._thread.start()

    def _run(self, model, device):
        t0 = time.perf_counter()
        try:
            build_kernels(model, device)
        except BaseException as e:  # noqa: BLE001 - the traced step builds its kernels itself
            self.error = e
        self.seconds = time.perf_counter() - t0

    def note(self, slow_s: float = 10.0) -> str | None:
        """A line for the run's log where the build took ``slow_s`` or more (Warp compiled its kernels: once per
        machine and Warp version), else None."""
        if self.seconds is None or self.seconds < slow_s or self.error is not None:
            return None
        import warp as wp

        return (
            f"built MuJoCo Warp's kernels in {self.seconds:.0f} s (once per machine and warp-lang version; "
            f"kept in {wp.config.kernel_cache_dir})"
        )

    def wait(self, poll=lambda: None) -> None:
        """Until the build ends, calling ``poll`` (it may raise) while waiting."""
        while self._thread.is_alive():
            self._thread.join(0.1)
            poll()


def warp_device(device: jax.Device) -> str:
    """The Warp device of a JAX device: ``cuda:<n>`` for a GPU, ``cpu`` for the CPU."""
    return f"cuda:{device.local_hardware_id}" if device.platform == "gpu" else "cpu"


class WarpPhysics:
    """``n_substeps`` steps of MJX's Warp implementation of ``model`` per call, for MJX Data of any batch shape.
    ``graph_mode`` (none | jax | warp): how its kernels are captured into CUDA graphs; None is MJX's default."""

    def __init__(self, model: mujoco.MjModel, n_substeps: int, graph_mode: str | None = None):
        if not available():
            raise ValueError(
                "env.backend='warp' needs MJX's Warp implementation: pip install 'mjx-push[warp]' (warp-lang)"
            )
        self.n_substeps = int(n_substeps)
        self.contacts, self.rows = capacity(model)
        modes = {"none": "NONE", "jax": "JAX", "warp": "WARP"}
        if graph_mode is not None:
            from mujoco.mjx.warp import types as mjx_warp_types

            graph_mode = getattr(mjx_warp_types.GraphMode, modes[graph_mode])
        wmodel = mjx.put_model(model, impl="warp", graph_mode=graph_mode)
        # overflows come back as ``overflow``, not as lines printed from inside the kernels
        self.model = wmodel.replace(opt=wmodel.opt.replace(_impl=wmodel.opt._impl.replace(warn_overflow=0)))
        self._one = mjx.make_data(model, impl="warp", naconmax=self.contacts, njmax=self.rows)
        worlds = jax.custom_batching.custom_vmap(self._worlds)
        worlds.def_vmap(self._merge_vmap)
        self._worlds_fn = worlds
        single = jax.custom_batching.custom_vmap(self._single)
        single.def_vmap(self._single_vmap)
        self._single_fn = single

    def _template(self, n: int):
        """Warp Data for ``n`` worlds: the one-world Data with its shared contact arrays sized for ``n``."""
        d, impl = self._one, self._one._impl
        shared = {
            k: jnp.tile(v, (n,) + (1,) * (v.ndim - 1))
            for k, v in ((k, getattr(impl, k)) for k in type(impl).__annotations__ if k.startswith("contact__"))
            if v.ndim and v.shape[0] == self.contacts
        }
        return d.replace(_impl=impl.replace(naconmax=n * impl.naconmax, naccdmax=n * impl.naccdmax, **shared))

    def _worlds(self, ins: dict):
        """Step ``n`` worlds (every leaf of ``ins`` has the leading axis n): (outputs, overflow (n,))."""
        template = self._template(ins["qpos"].shape[0])

        def world(x):
            d = template.replace(**{k: v.astype(getattr(template, k).dtype) for k, v in x.items()})
            d = jax.lax.fori_loop(0, self.n_substeps, lambda _, d: mjx.step(self.model, d), d)
            return {k: getattr(d, k) for k in CURRENT}, (d._impl.overflow & CAPACITY_BITS) != 0

        return jax.vmap(world)(ins)

    def _merge_vmap(self, axis_size, in_batched, ins):
        """A vmap around ``_worlds``: its axis and the worlds' become one axis of worlds."""
        ins = _broadcast(axis_size, in_batched[0], ins)
        n = ins["qpos"].shape[1]
        out = self._worlds_fn(jax.tree.map(lambda x: x.reshape((axis_size * n,) + x.shape[2:]), ins))
        out = jax.tree.map(lambda x: x.reshape((axis_size, n) + x.shape[1:]), out)
        return out, jax.tree.map(lambda _: True, out)

    def _single(self, ins: dict):
        out = self._worlds_fn(jax.tree.map(lambda x: x[None], ins))
        return jax.tree.map(lambda x: x[0], out)

    def _single_vmap(self, axis_size, in_batched, ins):
        out = self._worlds_fn(_broadcast(axis_size, in_batched[0], ins))
        return out, jax.tree.map(lambda _: True, out)

    def __call__(self, data):
        """(``data`` after ``n_substeps`` Warp steps, overflow) for one env's Data (vmap batches it)."""
        ins = {k: getattr(data, k) for k in STATE_IN}
        out, overflow = self._single_fn(ins)
        return data.replace(**{k: v.astype(getattr(data, k).dtype) for k, v in out.items()}), overflow


def _broadcast(axis_size: int, batched: dict, ins: dict) -> dict:
    return jax.tree.map(lambda x, b: x if b else jnp.broadcast_to(x, (axis_size,) + x.shape), ins, batched)
