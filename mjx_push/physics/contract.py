"""The engine contract (docs/ENV.md, "Engines"): the MJX Data fields an engine reads, the fields every engine
writes back current after a control period, and ``Current``, the read-only view of a stepped Data through which a
task reads its observation, so that a field no engine keeps current is an error where it is read, not a stale value.

MuJoCo C and MJX-Warp step a copy of the state and write back only ``CURRENT``; sensordata, contacts, ``efc_*`` and
the force fields keep their input values there. A task that needs one of them adds it to ``POSE_OUT`` (and so to
what every engine writes back); ``tests/test_engines.py`` checks each engine against MJX-JAX on every field
``READABLE`` names."""

from __future__ import annotations

# what an engine reads from the env's Data: the state and the commands of the control period
STATE_IN = ("qpos", "qvel", "act", "ctrl", "mocap_pos", "mocap_quat", "qacc_warmstart", "time")
# the integrated state after the period's last physics step
STATE_OUT = ("qpos", "qvel", "act", "qacc_warmstart", "time")
# forward-pass fields of the last physics step, as mjx.step leaves them (positions before its integration)
POSE_OUT = ("xpos", "xquat", "xmat", "xipos", "site_xpos", "site_xmat", "geom_xpos", "geom_xmat", "cvel", "subtree_com")
CURRENT = STATE_OUT + POSE_OUT  # what every engine writes back
READABLE = frozenset(STATE_IN + POSE_OUT)  # what a task may read of a stepped Data: the engine's or its own inputs


class ContractError(AttributeError):
    """A task read a Data field that not every engine keeps current."""


class Current:
    """A read-only view of an MJX Data with the fields ``READABLE`` names; any other field is a ``ContractError``.
    It is a view for tracing (no pytree): pass the Data itself to jitted functions and engines."""

    __slots__ = ("_data",)

    def __init__(self, data):
        object.__setattr__(self, "_data", data._data if isinstance(data, Current) else data)

    def __getattr__(self, name: str):
        if name in READABLE:
            return getattr(self._data, name)
        raise ContractError(
            f"Data.{name} is not kept current by every engine (MuJoCo C and MJX-Warp write back only "
            f"{', '.join(CURRENT)}): compute it from these, or add it to POSE_OUT in mjx_push/physics/contract.py "
            f"and write it back in each engine"
        )

    def __setattr__(self, name, value):
        raise ContractError("Current is a read-only view; use data.replace(...) on the Data itself")
