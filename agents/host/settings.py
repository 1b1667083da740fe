"""Where a run's Config comes from: Hydra's composition of configs/ (train.py, the tools), or a run
directory's config.json (resume, evaluation); and how two configs differ."""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Mapping

from agents.config import HOST_KEYS, Config, build, register
from agents.errors import UsageError

CONFIG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "configs")


def from_hydra(cfg) -> Config:
    """The validated Config of a composed Hydra config (a DictConfig or a plain dict)."""
    from omegaconf import DictConfig, OmegaConf

    d = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    return build(d)


def compose_config(overrides, config_dir: str = CONFIG_DIR) -> Config:
    """The validated config ``train.py <overrides>`` would run, composed by Hydra outside a Hydra app
    (the tools'); a bad value is a UsageError."""
    from hydra import compose, initialize_config_dir

    register()
    with initialize_config_dir(config_dir=config_dir, version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    try:
        return from_hydra(cfg)
    except ValueError as e:
        raise UsageError(str(e)) from e


def holds_run(run_dir: str) -> bool:
    """Whether a directory already holds a run of this project (the config.json the runner writes)."""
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
    except ValueError as e:  # not JSON (a damaged file), not a run's config, or settings this version no longer accepts
        raise UsageError(f"{path}: {e}") from e


def write_run_config(cfg: Config, run_dir: str) -> None:
    """config.json: the run's settings (without HOST_KEYS), written atomically."""
    from agents.config import run_dict

    path = os.path.join(run_dir, "config.json")
    with open(path + ".tmp", "w") as f:
        json.dump(run_dict(cfg), f, indent=2)
    os.replace(path + ".tmp", path)


def with_host_settings(stored: Config, given: Config) -> Config:
    """A stored run's settings with this command's HOST_KEYS (where it logs, its cache)."""
    return dataclasses.replace(stored, **{k: getattr(given, k) for k in HOST_KEYS})


def _flat(d: Mapping[str, Any], prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def config_differences(given: Config, stored: Config, only=None) -> list:
    """'section.key: stored X, given Y' for each run setting (HOST_KEYS left out) where two configs
    differ (of the dotted keys in ``only``, when given). A given train.num_devices=0 ("all local
    devices") matches the count the stored run resolved it to."""
    a, b = _flat(dataclasses.asdict(given)), _flat(dataclasses.asdict(stored))
    if a.get("train.num_devices") == 0:
        a["train.num_devices"] = b.get("train.num_devices")
    keys = sorted(set(a) | set(b)) if only is None else sorted((set(a) | set(b)) & set(only))
    keys = [k for k in keys if k.split(".")[0] not in HOST_KEYS]
    return [f"{k}: stored {b.get(k)!r}, given {a.get(k)!r}" for k in keys if a.get(k) != b.get(k)]
