"""Train DDPG / SAC / TQC with in-graph HER on FrankaPush.

    python train.py algo=sac
    python train.py algo=tqc preset=cpu_smoke
    python train.py -m algo=ddpg,sac,tqc seed=0,1,2
    python train.py resume=runs/<run dir>      # continue from its last checkpoint
    python train.py -m hydra/launcher=submitit_slurm resume=auto ...   # a cluster sweep that survives requeues
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sys

from mjx_push import xla_flags

xla_flags.configure()  # before JAX starts its backends (mjx_push/xla_flags.py)

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402

from agents.host import settings  # noqa: E402

settings.register()


def _what_to_run(cfg, resume):
    """(Config, run dir, resuming). resume=null: a new run, refused in a directory that holds one;
    resume=<run dir>: that run with its stored settings, refused where the command line names other
    ones; resume=auto: the run in this job's directory with the same settings, or a new one there."""
    given = settings.from_hydra(cfg)
    if resume and resume != "auto":
        stored = settings.with_host_settings(settings.load_run_config(resume, key="resume"), given)
        diff = settings.config_differences(given, stored, only=settings.named_keys(HydraConfig.get().overrides.task))
        if diff:
            raise ValueError(f"resume={resume} continues that run with its stored settings, but the command line also "
                             f"gives other ones ({'; '.join(diff)}); drop them, or start a new run with them in "
                             f"another directory")
        return stored, resume, True
    run_dir = HydraConfig.get().runtime.output_dir
    if not settings.holds_run(run_dir):
        return given, run_dir, False
    if resume == "auto":
        stored = settings.with_host_settings(settings.load_run_config(run_dir), given)
        diff = settings.config_differences(given, stored)
        if diff:
            raise ValueError(f"resume=auto: {run_dir} holds a run started with other settings ({'; '.join(diff)}); "
                             f"pass the same overrides, or continue that run as it was with resume={run_dir}")
        return stored, run_dir, True
    raise ValueError(f"{run_dir} already holds a run (its config.json): a new run there would overwrite its files. "
                     f"Continue it with resume={run_dir} (its own stored settings) or resume=auto (only with the "
                     f"same settings), or start the new run in another directory (hydra.run.dir=...)")


def _remove_if_empty(path: str) -> None:
    """Remove a directory Hydra made for this command where nothing but its own records went into it."""
    if os.path.isdir(path) and not settings.holds_run(path) and set(os.listdir(path)) <= {".hydra", "train.log"}:
        shutil.rmtree(path, ignore_errors=True)


@hydra.main(config_path="configs", config_name="config", version_base="1.3")
def main(cfg) -> None:
    logging.getLogger("jax").setLevel(logging.WARNING)  # Hydra's INFO level would print JAX's backend probing
    hydra_dir = HydraConfig.get().runtime.output_dir
    try:
        run_cfg, run_dir, resuming = _what_to_run(cfg, cfg.get("resume"))
        from agents.host.program import resolve_devices

        resolve_devices(run_cfg)  # the device count and what must divide by it, before any compile
    except ValueError as e:
        _remove_if_empty(hydra_dir)
        settings.exit_config_error(str(e))
    if os.path.abspath(run_dir) != os.path.abspath(hydra_dir):
        _remove_if_empty(hydra_dir)  # resume=<run dir>: that directory gets the records
    from agents.errors import UsageError
    from agents.host import run_lock
    from agents.host.metrics import tee, is_complete

    if resuming and is_complete(run_dir):
        with tee(sys.stdout, os.path.join(run_dir, "train.log")) as stream:  # where a launcher looks for the last word
            print(f"done: {run_dir} is already complete; nothing to train (summary in {run_dir}/summary.json)",
                  file=stream, flush=True)
        return
    try:
        with run_lock.held(run_dir), tee(sys.stdout, os.path.join(run_dir, "train.log")) as stream:
            _train(run_cfg, run_dir, resuming, stream)
    except UsageError as e:  # the run is in use, its memory does not fit, or no checkpoint of it can be read
        print(f"error: {e}", file=sys.stderr, flush=True)
        sys.exit(2)


def _train(run_cfg, run_dir: str, resuming: bool, stream) -> None:
    """Train (or continue) the run, and exit as a signal would where one stopped it."""
    from agents.host import compile_cache
    from agents.host.runner import run

    print(f"run directory: {run_dir}", file=stream, flush=True)
    compile_cache.enable(run_cfg.compile_cache, stream=stream)
    try:
        summary = run(run_cfg, run_dir, resume=resuming, stream=stream)
    except KeyboardInterrupt:  # Ctrl-C before the first chunk (compile, prefill): nothing to save yet
        print(f"interrupted before the first chunk; nothing was trained. Start again with the same command"
              f"{f' (resume={run_dir} continues from its last checkpoint)' if resuming else ''}.",
              file=sys.stderr, flush=True)
        stream.flush()
        os._exit(130)  # without the interpreter's teardown, which XLA's compile threads can crash
    if summary["stopped_by"] in ("SIGTERM", "SIGINT"):  # checkpointed and resumable: exit as the signal would
        import signal

        sys.exit(128 + signal.Signals[summary["stopped_by"]])


if __name__ == "__main__":
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra's own composition errors reach the except below
    try:
        main()
    except Exception as e:  # noqa: BLE001 - only Hydra's and OmegaConf's errors are told as config errors
        message = settings.hydra_error(e)
        if message is None:
            raise
        settings.exit_config_error(message)
