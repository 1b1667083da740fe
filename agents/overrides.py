"""Check train.py's command-line overrides against the composed config before Hydra runs.

Hydra answers a misspelled key (``train.num_env=4``) with "Key 'num_env' is not in struct ... To
append to your config use +train.num_env=4", which sends a user to a second, different error, and
an unknown group choice (``algo=ppo``) with its config search path. ``check`` gives one line that
names the key, the nearest existing keys and, for an agent setting of another algorithm, which
algorithm reads it; train.py prints it and exits 2 before Hydra creates a run directory.

Only plain ``key=value`` overrides are checked; ``+``/``++``/``~`` overrides, ``hydra.*`` and
``hydra/...`` keys, sweep functions (``choice(...)``, ``range(...)``) and runs with their own
``--config-path``/``--config-name`` are left to Hydra.
"""

from __future__ import annotations

import difflib
import itertools
import os
from typing import Dict, List, Optional, Sequence, Set

GROUPS = ("algo", "env", "preset")
_VALUE_FLAGS = {"--cfg", "-c", "--package", "-p", "--info", "-i", "--experimental-rerun"}
_OWN_CONFIG_FLAGS = ("--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd")


def choices(config_dir: str, group: str) -> List[str]:
    """The options of a config group: the YAML files in configs/<group>/."""
    return sorted(f[:-5] for f in os.listdir(os.path.join(config_dir, group)) if f.endswith(".yaml"))


def _keys(config_dir: str, selection: Dict[str, str]) -> Set[str]:
    """Every dotted key of the config composed with these group choices."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=os.path.abspath(config_dir), version_base=None):
        cfg = compose("config", overrides=[f"{g}={v}" for g, v in selection.items()])
    keys: Set[str] = set()
    _walk(OmegaConf.to_container(cfg, resolve=False), "", keys)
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


def check(argv: Sequence[str], config_dir: str) -> Optional[str]:
    """An error message for the first override that names no setting, else None."""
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
    keys = {tuple(sorted(s.items())): _keys(config_dir, s) for s in selections}
    for key, _ in overrides:
        if key in GROUPS:
            continue
        for sel, known in keys.items():
            if key not in known:
                return _unknown(key, known, dict(sel), config_dir)
    return None


def _unknown(key: str, known: Set[str], selection: Dict[str, str], config_dir: str) -> str:
    section = key.rsplit(".", 1)[0] + "." if "." in key else ""
    siblings = sorted(k for k in known if k.startswith(section) and "." not in k[len(section):])
    near = difflib.get_close_matches(key, siblings, n=3, cutoff=0.6)
    listing = f"the {section}* keys are {[k[len(section):] for k in siblings]}" if section else \
        f"the top-level keys are {siblings}"
    if section == "agent.":
        readers = [a for a in choices(config_dir, "algo") if key in _keys(config_dir, {**selection, "algo": a})]
        if readers:
            return (f"{key} is read only by algo={'|'.join(readers)}, not by algo={selection.get('algo', 'sac')} "
                    f"({listing})")
    hint = f"; did you mean {' or '.join(near)}?" if near else ""
    return f"{key} is not a setting{hint} ({listing})"
