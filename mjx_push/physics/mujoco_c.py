"""MuJoCo C as the physics of a control step, called from jitted code (``env.backend=mujoco``; docs/ENV.md,
"Engines"). ``CPhysics(model, n_substeps)(data)`` has ``FrankaEnv.physics``'s contract: a ``jax.pure_callback``
hands the batch's ``STATE_IN`` to host threads, each stepping its share with ``mj_step`` in float64 on its own
``MjData``, and writes back ``CURRENT`` (``mjx_push.physics.contract``); every other Data field keeps its input value. A
state MuJoCo resets (BADQPOS / BADQVEL / BADQACC) comes back as NaN qpos and qvel, for the env's guard."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_push.physics.contract import CURRENT, STATE_IN

BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)


def default_threads() -> int:
    """Host threads that step envs: the CPUs this process may run on."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


class CPhysics:
    """``n_substeps`` MuJoCo C steps of ``model`` per call, for MJX Data of any batch shape."""

    def __init__(self, model: mujoco.MjModel, n_substeps: int, threads: int | None = None):
        platform = jax.default_backend()
        if platform != "cpu":
            raise ValueError(
                f"env.backend='mujoco' steps MuJoCo C on host threads and needs JAX on the CPU (JAX runs on "
                f"{platform}); use env.backend=mjx on an accelerator"
            )
        self.model = model
        self.n_substeps = int(n_substeps)
        self.threads = threads or default_threads()
        self._datas = [mujoco.MjData(model) for _ in range(self.threads)]
        self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="mjx_push_c") if self.threads > 1 else None

    def _step_slice(self, d: mujoco.MjData, ins: dict, outs: dict, lo: int, hi: int) -> None:
        m, n = self.model, self.n_substeps
        for i in range(lo, hi):
            for k in STATE_IN:
                if k == "time":
                    d.time = ins[k][i, 0]
                else:
                    getattr(d, k)[:] = ins[k][i].reshape(getattr(d, k).shape)
            for w in BAD_STATE:
                d.warning[w].number = 0
            mujoco.mj_step(m, d, nstep=n)
            for k in CURRENT:
                outs[k][i] = d.time if k == "time" else getattr(d, k).reshape(outs[k].shape[1:])
            if any(d.warning[w].number for w in BAD_STATE):
                outs["qpos"][i], outs["qvel"][i] = np.nan, np.nan

    def _host_step(self, specs: dict, *arrays):
        lead = arrays[0].shape[:-1]  # the batch dims vmap added (none for one env)
        size = int(np.prod(lead, dtype=int))
        ins = {}
        for k, a in zip(STATE_IN, arrays):
            a = np.asarray(a, np.float64)
            ins[k] = a.reshape((size,) + a.shape[len(lead) :])
        outs = {k: np.empty((size,) + s.shape, np.float64) for k, s in specs.items()}
        if self._pool is None or size < 2:
            self._step_slice(self._datas[0], ins, outs, 0, size)
        else:
            bounds = np.linspace(0, size, min(self.threads, size) + 1).astype(int)
            jobs = [
                self._pool.submit(self._step_slice, self._datas[j], ins, outs, bounds[j], bounds[j + 1])
                for j in range(len(bounds) - 1)
            ]
            for job in jobs:
                job.result()
        return tuple(outs[k].reshape(lead + s.shape).astype(s.dtype) for k, s in specs.items())

    def __call__(self, data):
        """``data`` after ``n_substeps`` MuJoCo C steps (one env's Data; vmap batches it)."""
        names = CURRENT
        specs = {k: jax.ShapeDtypeStruct(getattr(data, k).shape, getattr(data, k).dtype) for k in names}
        # "time" is a scalar per env: a trailing axis puts the batch dims of every input in front
        ins = [jnp.reshape(data.time, (1,)) if k == "time" else getattr(data, k) for k in STATE_IN]
        outs = jax.pure_callback(
            partial(self._host_step, specs), tuple(specs.values()), *ins, vmap_method="broadcast_all"
        )
        return data.replace(**dict(zip(names, outs)))
