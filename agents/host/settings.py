"""Where a run's Config comes from: Hydra's composition of configs/ over the schema's defaults
(train.py, the tools) or a run directory's config.json (resume, evaluation); how two configs differ;
the one-line message for a bad command line."""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from typing import Any, Mapping, Optional

from hydra.experimental.callback import Callback

from agents.config import HOST_KEYS, Config, build, run_dict, unknown
from agents.errors import UsageError

CONFIG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "configs")
PACKAGES = {"algo": "agent.", "env": "env.", "preset": ""}  # where each config group's files put their keys


def register() -> None:
    """Store the schema's defaults as Hydra's config ``schema`` (configs/config.yaml composes onto it):
    every field is a command-line key, and Hydra refuses a key that is none."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="schema", node=dataclasses.asdict(Config()))


def from_hydra(cfg) -> Config:
    """The validated Config of a composed Hydra config."""
    from omegaconf import OmegaConf

    return build({k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
                  for k in cfg if k != "hydra"})


def hydra_error(e: BaseException) -> Optional[str]:
    """The one line for a Hydra or OmegaConf error in composing the command line (a key that names no
    setting, a group choice that does not exist, bad override syntax); None for any other error."""
    from hydra.errors import HydraException, MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    cause = e.__cause__
    if isinstance(e, MissingConfigException) and e.options and e.missing_cfg_file:
        group, _, choice = e.missing_cfg_file.rpartition("/")
        return f"{group}={choice!r} is not allowed; choose one of {sorted(e.options)}"
    if isinstance(cause, (ConfigAttributeError, ConfigKeyError)) and cause.full_key \
            and not cause.full_key.startswith("hydra."):
        return unknown(cause.full_key)
    if isinstance(e, (HydraException, OmegaConfBaseException)):
        lines = str(e).splitlines() + (str(cause).splitlines()[:1] if isinstance(cause, OmegaConfBaseException) else [])
        return "; ".join(l.strip() for l in lines if l.strip())
    return None


def exit_config_error(message: str):
    print(f"config error: {message}", file=sys.stderr)
    sys.exit(2)


def _refuse_if_bad(compose, job: str = "") -> None:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        from_hydra(compose())
    except (HydraException, OmegaConfBaseException) as e:
        exit_config_error(job + hydra_error(e))
    except ValueError as e:
        exit_config_error(job + str(e))


class CheckJobs(Callback):
    """Every job's config built, and a bad one refused (one line, exit code 2), before Hydra makes a
    directory for any job (configs/config.yaml names this callback). An exit, since Hydra turns a
    callback's exceptions into warnings."""

    def on_run_start(self, config, **kwargs) -> None:
        _refuse_if_bad(lambda: config)

    def on_multirun_start(self, config, **kwargs) -> None:
        from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
        from hydra.core.global_hydra import GlobalHydra
        from hydra.core.override_parser.overrides_parser import OverridesParser

        loader = GlobalHydra.instance().hydra.config_loader
        overrides = OverridesParser.create().parse_overrides(list(config.hydra.overrides.task))
        for job in BasicSweeper.split_arguments(overrides, None)[0]:
            _refuse_if_bad(lambda: loader.load_sweep_config(config, job), f"job {' '.join(job)}: ")


def compose(overrides, config_dir: str = CONFIG_DIR):
    """The Hydra config ``train.py <overrides>`` composes, outside a Hydra app (the tools'); UsageError
    with train.py's message where Hydra cannot compose it."""
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    register()
    try:
        with initialize_config_dir(config_dir=config_dir, version_base="1.3"):
            return hydra_compose(config_name="config", overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as e:
        raise UsageError(hydra_error(e)) from e


def compose_config(overrides, config_dir: str = CONFIG_DIR) -> Config:
    """The validated config ``train.py <overrides>`` would run; UsageError for a bad one."""
    composed = compose(overrides, config_dir)
    try:
        return from_hydra(composed)
    except ValueError as e:
        raise UsageError(str(e)) from e


def named_keys(overrides, config_dir: str = CONFIG_DIR) -> set:
    """The dotted keys that command-line overrides set: their own, and a group choice's (algo=, env=,
    preset=) the keys its file sets."""
    from omegaconf import OmegaConf

    named = set()
    for o in overrides:
        key, _, choice = o.lstrip("+~").partition("=")
        if key in PACKAGES:
            group_file = OmegaConf.load(os.path.join(config_dir, key, f"{choice}.yaml"))
            named |= {PACKAGES[key] + k for k in _flat(OmegaConf.to_container(group_file) or {})}
        else:
            named.add(key)
    return named


def holds_run(run_dir: str) -> bool:
    """Whether a directory holds a run of this project (the config.json the runner writes)."""
    return os.path.exists(os.path.join(run_dir, "config.json"))


def load_run_config(run_dir: str, key: str = "run_dir") -> Config:
    """The validated config a run directory was started with (its config.json); ``key`` names the
    argument that gave the directory in the error for one that holds no run."""
    path = os.path.join(run_dir, "config.json")
    if not os.path.exists(path):
        raise UsageError(f"{key}={run_dir!r} is not allowed; it must be a run directory holding config.json")
    try:
        with open(path) as f:
            stored = json.load(f)
        missing = [k for k in ("env", "agent", "train") if not isinstance(stored, dict) or k not in stored]
        if missing:
            raise ValueError(f"it is not a run's config (no {', '.join(missing)} section)")
        return build(stored)
    except ValueError as e:  # not JSON (a damaged file), not a run's, or settings this version does not accept
        raise UsageError(f"{path}: {e}") from e


def write_run_config(cfg: Config, run_dir: str) -> None:
    """config.json: the run's settings (host settings left out), written atomically."""
    path = os.path.join(run_dir, "config.json")
    with open(path + ".tmp", "w") as f:
        json.dump(run_dict(cfg), f, indent=2)
    os.replace(path + ".tmp", path)


def with_host_settings(stored: Config, given: Config) -> Config:
    """A stored run's settings with this command's host settings (where it logs, its cache)."""
    return dataclasses.replace(stored, **{k: getattr(given, k) for k in HOST_KEYS})


def _flat(d: Mapping[str, Any], prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def config_differences(given: Config, stored: Config, only=None) -> list:
    """'section.key: stored X, given Y' for each run setting where two configs differ (of the dotted
    keys in ``only``, when given). A given train.num_devices=0 (all local devices) matches the count
    the stored run resolved it to."""
    a, b = _flat(run_dict(given)), _flat(run_dict(stored))
    if a.get("train.num_devices") == 0:
        a["train.num_devices"] = b.get("train.num_devices")
    keys = sorted(set(a) | set(b)) if only is None else sorted((set(a) | set(b)) & set(only))
    return [f"{k}: stored {b.get(k)!r}, given {a.get(k)!r}" for k in keys if a.get(k) != b.get(k)]
