"""Settings declared once, in dataclass fields (``setting``), typed and checked when a ``Section`` is made; ``make``
builds nested sections from plain mappings. Every refusal is one line naming the key, the value as given and what
is allowed. mjx_push and agents both build their settings on it; it imports neither."""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import typing
from typing import Mapping


def setting(default, help: str, *, choices=None, ge=None, gt=None, le=None, **extra):
    """A field: default (a class: its instance), help, allowed values (``choices``; ``ge``/``gt`` <= v <= ``le``),
    ``extra`` metadata."""
    meta = dict(help=help, choices=choices, ge=ge, gt=gt, le=le, **extra)
    if isinstance(default, type):
        return dataclasses.field(default_factory=default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def did_you_mean(name: str, names, n: int = 1, quote: bool = False, prefix: str = "") -> str:
    """'did you mean <the nearest of names>?' (up to ``n``, ``prefix`` before each, repr'd where ``quote``), or ''
    where none is near: the one hint every unknown name gets (settings, commands, env ids)."""
    near = [prefix + m for m in difflib.get_close_matches(name, list(names), n=n, cutoff=0.6)]
    return f"did you mean {' or '.join(repr(m) if quote else m for m in near)}?" if near else ""


def message(key: str, value, allowed: str) -> str:
    return f"{key}={list(value) if isinstance(value, tuple) else value!r} is not allowed; {allowed}"


def fail(key: str, value, allowed: str):
    """Raise the one config error: the key, the value as given, and what is allowed."""
    raise ValueError(message(key, value, allowed))


_BAD = object()
_WORDS = {bool: "true or false", str: "a string", int: "an integer", float: "a finite number"}


def _cast(t, v):
    """``v`` as a ``t``: integral floats as ints, ints as floats, numbers as strings; else _BAD."""
    if t is bool or isinstance(v, bool):
        return v if t is bool and isinstance(v, bool) else _BAD
    if t is int:
        return int(v) if isinstance(v, int) or (isinstance(v, float) and v.is_integer()) else _BAD
    if t is float:
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else _BAD
    return v if isinstance(v, str) else str(v) if isinstance(v, (int, float)) else _BAD


def base_type(t):
    """``Optional[X]`` -> ``X``; other types unchanged."""
    return next(a for a in typing.get_args(t) if a is not type(None)) if typing.get_origin(t) is typing.Union else t


def _allowed(t, m: Mapping) -> str:
    null, t = " or null" if base_type(t) is not t else "", base_type(t)
    if m["choices"]:
        return f"choose one of {m['choices']}{null}"
    many = typing.get_origin(t) is tuple
    word = f"a non-empty list of {_WORDS[typing.get_args(t)[0]].split(' ', 1)[1]}s" if many else _WORDS[t]
    n = lambda x: f"{x:g}" if isinstance(x, float) else str(x)
    ge, gt, le = m["ge"], m["gt"], m["le"]
    lo = (f"[{n(ge)}", f" >= {n(ge)}") if ge is not None else (f"({n(gt)}", f" > {n(gt)}") if gt is not None else None
    if lo and le is not None:
        return f"it must be {word} in {lo[0]}, {n(le)}]{null}"
    return f"it must be {word}{lo[1] if lo else f' <= {n(le)}' if le is not None else ''}{null}"


def _ok(v, m: Mapping) -> bool:
    ge, gt, le, choices = m["ge"], m["gt"], m["le"], m["choices"]
    if v is _BAD or (choices and v not in choices):
        return False
    return not ((ge is not None and v < ge) or (gt is not None and v <= gt) or (le is not None and v > le))


def value(key: str, t, m: Mapping, v):
    """``v`` as a field of type ``t`` and declaration ``m`` holds it, or the config error naming ``key``."""
    base = base_type(t)
    if v is None and base is not t:
        return None
    many = typing.get_origin(base) is tuple
    if many:
        out = tuple(_cast(typing.get_args(base)[0], x) for x in v) if isinstance(v, (list, tuple)) else ()
    else:
        out = (_cast(base, v),)
    if not out or not all(_ok(x, m) for x in out):
        fail(key, v, _allowed(t, m))
    return out if many else out[0]


@functools.cache
def declared(cls):
    """(type hints, fields by name) of a dataclass."""
    return typing.get_type_hints(cls), {f.name: f for f in dataclasses.fields(cls)}


def _prefix(cls) -> str:
    """'<name>.' of a section's keys, the name its class's without "Config"; '' for the root ``Config``."""
    name = cls.__name__[: -len("Config")].lower()
    return f"{name}." if name else ""


def unknown(root, key: str) -> str:
    """The error for a key that names no setting of ``root`` or of its sections, with the nearest ones."""
    section, _, name = key.partition(".")
    cls = declared(root)[0].get(section) if name else None
    cls, name, where = (cls, name, f"{section}.") if dataclasses.is_dataclass(cls) else (root, section, "")
    names = list(declared(cls)[1])
    hint, keys = did_you_mean(name, names, n=3, prefix=where), f"{where}*" if where else "top-level"
    return f"{key} is not a setting{'; ' + hint if hint else ''} (the {keys} keys are {names})"


def make(cls, values, root=None):
    """A ``cls`` of a mapping of its settings, each section of its own mapping (null: its defaults); a key that
    names no setting of ``root`` (default ``cls``) is refused with the nearest ones."""
    root, at, (hints, fields) = root or cls, _prefix(cls), declared(cls)
    if not isinstance(values, Mapping):
        fail(at[:-1] or "config", values, f"it must be a mapping of {f'{at}* keys' if at else 'settings'}")
    for k in values:
        if k not in fields:
            raise ValueError(unknown(root, at + k))
    sections = {k: make(t, values.get(k) or {}, root) for k, t in hints.items() if dataclasses.is_dataclass(t)}
    return cls(**{**values, **sections})


class Section:
    """A frozen dataclass that types and checks its fields when made, then its relations: ``_relations`` yields
    (holds, message) pairs. Its keys are named ``_prefix(cls) + field``."""

    def __post_init__(self):
        (hints, fields), at = declared(type(self)), _prefix(type(self))
        for k, f in fields.items():
            if not dataclasses.is_dataclass(hints[k]):
                object.__setattr__(self, k, value(at + k, hints[k], f.metadata, getattr(self, k)))
        for holds, msg in self._relations():
            if not holds:
                raise ValueError(msg)

    def _relations(self):
        return ()
