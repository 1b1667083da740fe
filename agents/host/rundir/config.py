"""A run directory's config.json: whether it holds a run, the settings it was started with, how others differ,
and which run a train command trains where."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from typing import Any, Mapping

from agents.config import HOST_KEYS, Config, build, run_dict
from agents.errors import UsageError
from agents.host.rundir.files import write_file


def holds_run(run_dir: str) -> bool:
    return os.path.exists(os.path.join(run_dir, "config.json"))


def load_run_config(run_dir: str, key: str = "run_dir") -> Config:
    """The validated config a run was started with; ``key``: the argument named where ``run_dir`` holds none."""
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
    """config.json, written atomically, without the host settings (RunWriteError if it cannot be written)."""
    write_file(os.path.join(run_dir, "config.json"), json.dumps(run_dict(cfg), indent=2))


def record_extension(cfg: Config, run_dir: str) -> None:
    """Store a resumed run's larger train.total_env_steps (``choose_run``) in its config.json, its other stored
    settings as they are, so that later resumes continue to it."""
    stored = load_run_config(run_dir)
    if cfg.train.total_env_steps > stored.train.total_env_steps:
        train = dataclasses.replace(stored.train, total_env_steps=cfg.train.total_env_steps)
        write_run_config(dataclasses.replace(stored, train=train), run_dir)


def flat(d: Mapping[str, Any], prefix: str = "") -> dict:
    """{dotted key: value} of a nested mapping."""
    out = {}
    for k, v in d.items():
        out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def config_differences(given: Config, stored: Config, only=None) -> list:
    """'section.key: stored X, given Y' where two configs differ (in ``only``); a given num_devices=0 or
    evaluation=auto matches any (config.json stores what they resolved to)."""
    a, b = flat(run_dict(given)), flat(run_dict(stored))
    for key, auto in (("train.num_devices", 0), ("train.evaluation", "auto")):
        if a.get(key) == auto:
            a[key] = b.get(key)
    keys = sorted(set(a) | set(b)) if only is None else sorted((set(a) | set(b)) & set(only))
    return [f"{k}: stored {b.get(k)!r}, given {a.get(k)!r}" for k in keys if a.get(k) != b.get(k)]


EXTENDS = "train.total_env_steps"  # the one setting a resume=<dir> may change: a larger value trains the run on


def choose_run(given: Config, job_dir: str, named: set, explicit: frozenset = frozenset()):
    """(settings, run dir, resuming) of a train command, or ValueError. resume=null: a new run in
    ``job_dir``; resume=<dir>: that run, if the keys the command names (``named``) are as stored, except a
    larger train.total_env_steps set on the command line itself (``explicit``, not through a preset), which
    trains it on to that many env steps; resume=auto: the run in ``job_dir`` if all settings are as stored,
    else a new one there."""
    resume = given.resume
    run_dir = job_dir if resume in (None, "auto") else resume
    if resume is None or (resume == "auto" and not holds_run(run_dir)):
        if holds_run(run_dir):
            raise ValueError(
                f"{run_dir} already holds a run (its config.json): a new run there would overwrite "
                f"its files. Continue it with resume={run_dir} (its own stored settings) or resume=auto "
                f"(only with the same settings), or start the new run elsewhere (hydra.run.dir=...)"
            )
        return given, run_dir, False
    stored = dataclasses.replace(load_run_config(run_dir, key="resume"), **{k: getattr(given, k) for k in HOST_KEYS})
    diff = config_differences(given, stored, only=named if resume != "auto" else None)
    more, was = given.train.total_env_steps, stored.train.total_env_steps
    trains_on = resume != "auto" and EXTENDS in explicit
    if trains_on and more < was:
        raise ValueError(
            f"resume={resume}: train.total_env_steps={more} is fewer than the run's own {was}; a resume may "
            f"only train a run on (a larger train.total_env_steps), or drop the setting to continue it as it was"
        )
    extends = trains_on and more > was
    # resume=auto with less: the same job again after its run was trained on, which continues that run as it is now
    if extends or (resume == "auto" and more < was):
        diff = [d for d in diff if not d.startswith(EXTENDS + ":")]
    if extends:
        stored = dataclasses.replace(stored, train=dataclasses.replace(stored.train, total_env_steps=more))
    if diff and resume == "auto":
        raise ValueError(
            f"resume=auto: {run_dir} holds a run started with other settings ({'; '.join(diff)}); "
            f"pass the same overrides, or continue that run as it was with resume={run_dir}"
        )
    if diff:
        on = f" (to train it on, give {EXTENDS}=<more> on the command line itself)" if EXTENDS in named else ""
        raise ValueError(
            f"resume={resume} continues that run with its stored settings, but the command line also "
            f"gives other ones ({'; '.join(diff)}); drop them, or start a new run with them elsewhere{on}"
        )
    return stored, run_dir, True


def remove_if_empty(path: str) -> None:
    """Remove a directory Hydra made for a command where nothing but Hydra's own records went into it."""
    if os.path.isdir(path) and not holds_run(path) and set(os.listdir(path)) <= {".hydra", "train.log"}:
        shutil.rmtree(path, ignore_errors=True)
