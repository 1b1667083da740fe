"""Check train.py's command-line overrides against the composed config before Hydra runs.

Hydra answers a misspelled key (``train.num_env=4``) with "Key 'num_env' is not in struct ... To
append to your config use +train.num_env=4", which sends a user to a second, different error, and
an unknown group choice (``algo=ppo``) with its config search path. ``check`` gives one line that
names the key, the nearest existing keys and, for an agent setting of another algorithm, which
algorithm reads it; train.py prints it and exits 2 before Hydra creates a run directory.

It also gives the one-line message for a value of the wrong type (``train.batch_size=abc``), which
Hydra would report as a composition error with exit code 1 after making a run directory, and names
the algorithm that reads an ``agent.*`` key the chosen one ignores (the schema holds every key).

Only plain ``key=value`` overrides are checked; ``+``/``++``/``~`` overrides, ``hydra.*`` and
``hydra/...`` keys, sweep functions (``choice(...)``, ``range(...)``) and runs with their own
``--config-path``/``--config-name`` are left to Hydra.
"""

from __future__ import annotations

import difflib
import itertools
import os
from typing import Dict, List, Optional, Sequence, Set

from agents.config import ALGOS, agent_keys, register

GROUPS = ("algo", "env", "preset")
_VALUE_FLAGS = {"--cfg", "-c", "--package", "-p", "--info", "-i", "--experimental-rerun"}
_OWN_CONFIG_FLAGS = ("--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd")


def choices(config_dir: str, group: str) -> List[str]:
    """The options of a config group: the YAML files in configs/<group>/."""
    return sorted(f[:-5] for f in os.listdir(os.path.join(config_dir, group)) if f.endswith(".yaml"))


def _compose(config_dir: str, selection: Dict[str, str], overrides: Sequence[str] = ()) -> dict:
    """The config composed with these group choices and overrides, as a plain dict (unresolved)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    register()
    with initialize_config_dir(config_dir=os.path.abspath(config_dir), version_base=None):
        cfg = compose("config", overrides=[f"{g}={v}" for g, v in selection.items()] + list(overrides))
    return OmegaConf.to_container(cfg, resolve=False)


def _keys(composed: dict) -> Set[str]:
    """Every dotted key of a composed config."""
    keys: Set[str] = set()
    _walk(composed, "", keys)
    return keys


def plain(argv: Sequence[str]) -> Optional[List[tuple]]:
    """(key, value) of the plain overrides in argv; None when Hydra is pointed at another config."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a.startswith(_OWN_CONFIG_FLAGS):
            return None
        if a.startswith("-"):
            skip = a in _VALUE_FLAGS
            continue
        if "=" not in a or a[0] in "+~":
            continue
        key, value = a.split("=", 1)
        if key.startswith("hydra") or "/" in key or "@" in key:
            continue
        out.append((key, value))
    return out


def integral_ints(argv: Sequence[str]) -> List[str]:
    """argv with integer settings given as integral floats written as integers (``train.buffer_size=1e6``
    -> ``=1000000``), before Hydra's schema sees them; other values are left for the checks."""
    from agents.config import SECTIONS, is_int_field

    out = []
    for a in argv:
        key, sep, value = a.partition("=")
        section, _, name = key.partition(".")
        if sep and section in SECTIONS and name and "." not in name and is_int_field(SECTIONS[section], name):
            try:
                f = float(value)
            except ValueError:
                f = None
            if f is not None and f.is_integer() and not value.strip().lstrip("+-").isdigit():
                a = f"{key}={int(f)}"
        out.append(a)
    return out


def keys_set_by(yaml_path: str) -> Set[str]:
    """The dotted keys a config file sets (a preset's, say), including its section prefixes."""
    from omegaconf import OmegaConf

    keys: Set[str] = set()
    _walk(OmegaConf.to_container(OmegaConf.load(yaml_path), resolve=False), "", keys)
    return keys


def _walk(d, prefix: str, keys: Set[str]) -> None:
    for k, v in d.items():
        keys.add(prefix + k)
        if isinstance(v, dict):
            _walk(v, f"{prefix}{k}.", keys)


def _is_sweep(value: str) -> bool:
    """A multirun value (a,b or a sweep function), which Hydra expands into several jobs."""
    return "(" in value or ("," in value and not value.strip().startswith("["))


_TYPE_WORDS = {"Integer": "an integer", "Float": "a number", "Boolean": "true or false", "String": "a string"}


def _type_error(config_dir: str, selection: Dict[str, str], overrides) -> Optional[str]:
    """The message for an override whose value the schema's type refuses, else None."""
    from omegaconf.errors import ValidationError

    single = [f"{k}={v}" for k, v in overrides if k not in GROUPS and not _is_sweep(v)]
    try:
        _compose(config_dir, selection, single)
    except Exception as e:  # noqa: BLE001 - Hydra wraps OmegaConf's error; anything else is Hydra's to report
        cause = e
        while cause is not None and not isinstance(cause, ValidationError):
            cause = cause.__cause__
        if cause is None:
            return None
        first = str(cause).splitlines()[0]
        kind = next((w for t, w in _TYPE_WORDS.items() if first.endswith(t)), None)
        return (f"{cause.full_key}={getattr(cause, 'value', None)!r} is not allowed; "
                f"{'it must be ' + kind if kind else first}")
    return None


def check(argv: Sequence[str], config_dir: str) -> Optional[str]:
    """An error message for the first override that names no setting, a setting the chosen
    algorithm does not read, or a value of the wrong type; else None."""
    overrides = plain(argv)
    if overrides is None:
        return None
    given: Dict[str, List[str]] = {}
    for key, value in overrides:
        if key in GROUPS:
            if "(" in value:  # a sweep function: Hydra expands it
                return None
            allowed = choices(config_dir, key)
            for v in value.split(","):
                if v not in allowed:
                    return f"{key}={v!r} is not allowed; choose one of {allowed}"
            given[key] = value.split(",")
    selections = [dict(zip(given, combo)) for combo in itertools.product(*given.values())] or [{}]
    composed = {tuple(sorted(s.items())): _compose(config_dir, s) for s in selections}
    multirun = any(a in ("-m", "--multirun") for a in argv)
    for key, value in overrides:
        if key in GROUPS:
            continue
        for sel, cfg in composed.items():
            known = _keys(cfg)
            if key not in known:
                return _unknown(key, known)
            if not multirun and "(" not in value and _is_sweep(value) and isinstance(_get(cfg, key), list):
                return (f"{key}={value!r} is not allowed; a list is written in brackets: '{key}=[{value}]' "
                        f"(quoted for the shell)")
            algo = cfg["agent"]["algo"]
            if key.startswith("agent.") and key.count(".") == 1 and key[6:] not in agent_keys(algo):
                readers = [a for a in ALGOS if key[6:] in agent_keys(a)]
                return f"{key} is read only by algo={'|'.join(readers)}, not by algo={algo}"
    for sel in selections:
        error = _type_error(config_dir, sel, overrides)
        if error:
            return error
    return None


def _get(cfg: dict, key: str):
    for part in key.split("."):
        cfg = cfg.get(part) if isinstance(cfg, dict) else None
    return cfg


def _unknown(key: str, known: Set[str]) -> str:
    section = key.rsplit(".", 1)[0] + "." if "." in key else ""
    siblings = sorted(k for k in known if k.startswith(section) and "." not in k[len(section):])
    near = difflib.get_close_matches(key, siblings, n=3, cutoff=0.6)
    listing = f"the {section}* keys are {[k[len(section):] for k in siblings]}" if section else \
        f"the top-level keys are {siblings}"
    hint = f"; did you mean {' or '.join(near)}?" if near else ""
    return f"{key} is not a setting{hint} ({listing})"
