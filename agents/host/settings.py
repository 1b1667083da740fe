"""A run's Config from the command line: Hydra composes the configs (a checkout's ``configs/``, packaged into the
wheel as ``agents/configs/``) over the schema's defaults; a bad command line is one line, before Hydra makes a
directory for any job."""

from __future__ import annotations

import dataclasses
import itertools
import os
import sys
from typing import Optional

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException, MissingConfigException
from hydra.experimental.callback import Callback
from omegaconf import OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

from agents.config import Config, build
from agents.errors import UsageError
from agents.host.rundir.config import flat
from fieldcheck import unknown

_AGENTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG_DIR = os.path.join(_AGENTS, "configs")  # an installed wheel's, else the checkout's top-level configs/
if not os.path.isfile(os.path.join(CONFIG_DIR, "config.yaml")):
    CONFIG_DIR = os.path.join(os.path.dirname(_AGENTS), "configs")
PACKAGES = {"algo": "agent.", "env": "env.", "preset": ""}  # where each config group's files put their keys


def register() -> None:
    """The dataclasses' defaults as Hydra's config ``schema``, which configs/config.yaml composes onto."""
    ConfigStore.instance().store(name="schema", node=dataclasses.asdict(Config()))


def from_hydra(cfg) -> Config:
    """The validated Config of a composed Hydra config (its ``hydra`` node left out)."""
    return build(OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True))


def hydra_error(e: BaseException) -> Optional[str]:
    """The one line for an error in composing the command line; None for an error of another kind."""
    cause = e.__cause__
    if isinstance(e, MissingConfigException) and e.options and e.missing_cfg_file:
        group, _, choice = e.missing_cfg_file.rpartition("/")
        return f"{group}={choice!r} is not allowed; choose one of {sorted(e.options)}"
    key = cause.full_key if isinstance(cause, (ConfigAttributeError, ConfigKeyError)) else None
    if key and not key.startswith("hydra."):
        return unknown(Config, key)
    if isinstance(e, (HydraException, OmegaConfBaseException)):
        lines = str(e).splitlines() + (str(cause).splitlines()[:1] if isinstance(cause, OmegaConfBaseException) else [])
        return "; ".join(l.strip() for l in lines if l.strip())
    return None


def exit_config_error(message: str):
    print(f"config error: {message}", file=sys.stderr)
    sys.exit(2)


def _refuse_if_bad(load, job: str = "") -> None:
    try:
        from_hydra(load())
    except Exception as e:  # noqa: BLE001 - a bad config exits here; anything else is Hydra's to report
        message = hydra_error(e) or (str(e) if isinstance(e, ValueError) else None)
        if message is None:
            raise
        exit_config_error(job + message)


class CheckJobs(Callback):
    """Every job's config built, and a bad one refused (one line, exit code 2), before Hydra makes a directory for
    any job (configs/config.yaml names it); an exit, as Hydra turns a callback's exceptions into warnings."""

    def on_run_start(self, config, **kwargs) -> None:
        _refuse_if_bad(lambda: config)

    def on_multirun_start(self, config, **kwargs) -> None:
        if config.hydra.sweeper._target_.endswith(".BasicSweeper"):  # another sweeper's jobs are checked as they start
            loader = GlobalHydra.instance().hydra.config_loader
            for job in sweep_jobs(list(config.hydra.overrides.task)):
                _refuse_if_bad(lambda: loader.load_sweep_config(config, job), f"job {' '.join(job)}: ")


def sweep_jobs(overrides) -> list:
    """Each job's overrides of a multirun, in the order Hydra's basic sweeper runs them: the product of every
    swept key's values (``a=1,2``, ``range(...)``, ``choice(...)``), the other overrides in each job as given."""
    options = []
    for o in OverridesParser.create().parse_overrides(list(overrides)):
        values = o.sweep_string_iterator() if o.is_sweep_override() else [o.get_value_element_as_str()]
        options.append([f"{o.get_key_element()}={v}" for v in values])
    return [list(job) for job in itertools.product(*options)]


def compose(overrides, config_dir: str = CONFIG_DIR):
    """The Hydra config ``mjx-push train <overrides>`` composes (for the tools); UsageError where it cannot."""
    register()
    try:
        with hydra.initialize_config_dir(config_dir=config_dir, version_base="1.3"):
            return hydra.compose(config_name="config", overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as e:
        raise UsageError(hydra_error(e)) from e


def compose_config(overrides, config_dir: str = CONFIG_DIR) -> Config:
    """The validated config ``mjx-push train <overrides>`` would run; UsageError for a bad one."""
    try:
        return from_hydra(compose(overrides, config_dir))
    except ValueError as e:
        raise UsageError(str(e)) from e


def explicit_keys(overrides) -> set:
    """The dotted keys the overrides set themselves (``train.total_env_steps=...``), not through a group choice."""
    return {o.lstrip("+~").partition("=")[0] for o in overrides} - set(PACKAGES)


def named_keys(overrides, config_dir: str = CONFIG_DIR) -> set:
    """The dotted keys the overrides set: their own, and for a group choice (algo=, env=, preset=) its file's."""
    named = set()
    for o in overrides:
        key, _, choice = o.lstrip("+~").partition("=")
        if key in PACKAGES:
            group_file = OmegaConf.load(os.path.join(config_dir, key, f"{choice}.yaml"))
            named |= {PACKAGES[key] + k for k in flat(OmegaConf.to_container(group_file) or {})}
        else:
            named.add(key)
    return named
