"""A run's Config from the command line: Hydra composes the configs (``configs/`` of a checkout, packaged into the
wheel as ``agents/configs/``) over the schema's defaults; a bad command line is one line, before Hydra makes a
directory for any job."""

from __future__ import annotations

import dataclasses
import os
import sys
from typing import Optional

from hydra.experimental.callback import Callback

from agents.config import Config, build, unknown
from agents.errors import UsageError
from agents.host.rundir.config import flat


def _config_dir() -> str:
    """The Hydra configs: an installed wheel's ``agents/configs/``, else the checkout's top-level ``configs/``."""
    agents_dir = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    packaged = os.path.join(agents_dir, "configs")
    return (
        packaged
        if os.path.isfile(os.path.join(packaged, "config.yaml"))
        else os.path.join(os.path.dirname(agents_dir), "configs")
    )


CONFIG_DIR = _config_dir()
PACKAGES = {"algo": "agent.", "env": "env.", "preset": ""}  # where each config group's files put their keys


def register() -> None:
    """The dataclasses' defaults as Hydra's config ``schema``, which configs/config.yaml composes onto."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="schema", node=dataclasses.asdict(Config()))


def from_hydra(cfg) -> Config:
    """The validated Config of a composed Hydra config."""
    from omegaconf import OmegaConf

    return build(
        {
            k: OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
            for k in cfg
            if k != "hydra"
        }
    )


def hydra_error(e: BaseException) -> Optional[str]:
    """The one line for an error in composing the command line; None for an error of another kind."""
    from hydra.errors import HydraException, MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

    cause = e.__cause__
    if isinstance(e, MissingConfigException) and e.options and e.missing_cfg_file:
        group, _, choice = e.missing_cfg_file.rpartition("/")
        return f"{group}={choice!r} is not allowed; choose one of {sorted(e.options)}"
    if (
        isinstance(cause, (ConfigAttributeError, ConfigKeyError))
        and cause.full_key
        and not cause.full_key.startswith("hydra.")
    ):
        return unknown(cause.full_key)
    if isinstance(e, (HydraException, OmegaConfBaseException)):
        lines = str(e).splitlines() + (str(cause).splitlines()[:1] if isinstance(cause, OmegaConfBaseException) else [])
        return "; ".join(l.strip() for l in lines if l.strip())
    return None


def exit_config_error(message: str):
    print(f"config error: {message}", file=sys.stderr)
    sys.exit(2)


def _refuse_if_bad(compose, job: str = "") -> None:
    try:
        from_hydra(compose())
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
        from hydra.core.global_hydra import GlobalHydra

        if not config.hydra.sweeper._target_.endswith(".BasicSweeper"):
            return  # another sweeper's jobs are each checked as they start
        loader = GlobalHydra.instance().hydra.config_loader
        for job in sweep_jobs(list(config.hydra.overrides.task)):
            _refuse_if_bad(lambda: loader.load_sweep_config(config, job), f"job {' '.join(job)}: ")


def sweep_jobs(overrides) -> list:
    """Each job's overrides of a multirun, in the order Hydra's basic sweeper runs them: the product of every
    swept key's values (``a=1,2``, ``range(...)``, ``choice(...)``), the other overrides in each job as given."""
    import itertools

    from hydra.core.override_parser.overrides_parser import OverridesParser

    options = []
    for o in OverridesParser.create().parse_overrides(list(overrides)):
        key = o.get_key_element()
        values = o.sweep_string_iterator() if o.is_sweep_override() else [o.get_value_element_as_str()]
        options.append([f"{key}={v}" for v in values])
    return [list(job) for job in itertools.product(*options)]


def compose(overrides, config_dir: str = CONFIG_DIR):
    """The Hydra config ``mjx-push train <overrides>`` composes (for the tools); UsageError where it cannot."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    register()
    try:
        with initialize_config_dir(config_dir=config_dir, version_base="1.3"):
            return hydra_compose(config_name="config", overrides=list(overrides))
    except (HydraException, OmegaConfBaseException) as e:
        raise UsageError(hydra_error(e)) from e


def compose_config(overrides, config_dir: str = CONFIG_DIR) -> Config:
    """The validated config ``mjx-push train <overrides>`` would run; UsageError for a bad one."""
    composed = compose(overrides, config_dir)
    try:
        return from_hydra(composed)
    except ValueError as e:
        raise UsageError(str(e)) from e


def named_keys(overrides, config_dir: str = CONFIG_DIR) -> set:
    """The dotted keys the overrides set: their own, and for a group choice (algo=, env=, preset=) its file's."""
    from omegaconf import OmegaConf

    named = set()
    for o in overrides:
        key, _, choice = o.lstrip("+~").partition("=")
        if key in PACKAGES:
            group_file = OmegaConf.load(os.path.join(config_dir, key, f"{choice}.yaml"))
            named |= {PACKAGES[key] + k for k in flat(OmegaConf.to_container(group_file) or {})}
        else:
            named.add(key)
    return named
