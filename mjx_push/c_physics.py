"""MuJoCo C as the physics of a control step, called from jitted code (``env.backend=mujoco``).

``CPhysics(model, n_substeps)(data)`` has the contract of ``FrankaEnv.physics``: an MJX ``Data``
in, the Data after ``n_substeps`` physics steps out. Inside, a ``jax.pure_callback`` hands the
batch's state (the ``STATE_IN`` fields) to host threads, each stepping its share of the envs with
``mujoco.mj_step`` on its own ``MjData`` (MuJoCo releases the GIL while it steps), and writes back
the state and the forward-pass fields the env reads (``STATE_OUT``, ``POSE_OUT``). Where MuJoCo
finds a non-finite or huge state and resets the data (its BADQPOS / BADQVEL / BADQACC warnings),
qpos and qvel come back NaN, so the env's non-finite guard handles the fault as it does MJX's. Every other Data
field keeps its input value: the contacts, constraint and mass-matrix fields of the result are not
the step's. CPU backends only (on an accelerator the callback would copy the batch to the host).

Each env is stepped as one sequential MuJoCo C simulation would step it, in float64, with the
solver's warm start carried in ``qacc_warmstart``; the Data holds float32, so the state is rounded
to float32 between control steps, as MJX's own state is.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import partial

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

STATE_IN = ("qpos", "qvel", "act", "ctrl", "mocap_pos", "mocap_quat", "qacc_warmstart", "time")
STATE_OUT = ("qpos", "qvel", "act", "qacc_warmstart", "time")
# forward-pass fields of the last substep, as mjx.step leaves them (positions before its integration)
BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
POSE_OUT = ("xpos", "xquat", "xmat", "xipos", "site_xpos", "site_xmat", "geom_xpos", "geom_xmat", "cvel", "subtree_com")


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
            for k in STATE_OUT + POSE_OUT:
                outs[k][i] = d.time if k == "time" else getattr(d, k).reshape(outs[k].shape[1:])
            if any(d.warning[w].number for w in BAD_STATE):  # MuJoCo reset a diverged state: report it as one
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
        names = STATE_OUT + POSE_OUT
        specs = {k: jax.ShapeDtypeStruct(getattr(data, k).shape, getattr(data, k).dtype) for k in names}
        # "time" is a scalar per env: a trailing axis puts the batch dims of every input in front
        ins = [jnp.reshape(data.time, (1,)) if k == "time" else getattr(data, k) for k in STATE_IN]
        outs = jax.pure_callback(partial(self._host_step, specs), tuple(specs.values()), *ins, vmap_method="broadcast_all")
        return data.replace(**dict(zip(names, outs)))
