"""Settings declared once, in dataclass fields: a default, a help line and the allowed values (``setting``), typed
and checked in one loop (``checked``, ``Section``), every refusal one line naming the key, the value as given and
what is allowed. The env package (``mjx_push.EnvConfig``) and the agents package (``agents.config``) both build on
it; it imports neither."""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import typing
from typing import Any, Callable, Mapping


def setting(default, help: str, *, choices=None, ge=None, gt=None, le=None, **extra):
    """A field: default, help, allowed values (``choices``; ``ge``/``gt`` <= v <= ``le``), ``extra`` metadata."""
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
    n = lambda x: f"{x:g}" if isinstance(x, float) else str(x)  # noqa: E731
    ge, gt, le = m["ge"], m["gt"], m["le"]
    lo, low = (
        (f"[{n(ge)}", f" >= {n(ge)}")
        if ge is not None
        else (f"({n(gt)}", f" > {n(gt)}")
        if gt is not None
        else ("", "")
    )
    return f"it must be {word}{f' in {lo}, {n(le)}]' if lo and le is not None else low}{null}"


def _ok(v, m: Mapping) -> bool:
    ge, gt, le, choices = m["ge"], m["gt"], m["le"], m["choices"]
    return (
        v is not _BAD
        and (not choices or v in choices)
        and not ((ge is not None and v < ge) or (gt is not None and v <= gt) or (le is not None and v > le))
    )


def value(key: str, t, m: Mapping, v):
    """``v`` as the field (type ``t``, declaration ``m``) holds it, or the config error naming ``key``."""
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


def checked(cls, prefix: str, values: Mapping[str, Any], unknown: Callable[[str], str] | None = None) -> dict:
    """A section's settings typed and checked by its fields; ``unknown(key)`` words the error for a non-field."""
    hints, fields = declared(cls)
    out = {}
    for k, v in values.items():
        if k not in fields:
            raise ValueError(unknown(prefix + k) if unknown else f"{prefix + k} is not a setting")
        out[k] = v if dataclasses.is_dataclass(hints[k]) else value(prefix + k, hints[k], fields[k].metadata, v)
    return out


class Section:
    """A frozen dataclass that checks its fields when made, then its relations: ``_relations`` yields (holds,
    message) pairs. Its keys are named ``<name>.<field>``, the name being the class's without "Config"."""

    def __post_init__(self):
        key = type(self).__name__[: -len("Config")].lower()
        for k, v in checked(type(self), f"{key}." if key else "", self.__dict__).items():
            object.__setattr__(self, k, v)
        for holds, msg in self._relations():
            if not holds:
                raise ValueError(msg)

    def _relations(self):
        return ()
