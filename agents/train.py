"""The train command, Hydra's main over the package's configs (configs/): ``mjx-push train <args>``, or
``python train.py <args>`` in a checkout (``mjx-push train -m ... resume=auto`` for a sweep that survives requeues).
Exit codes: 0 done; 2 a bad command line or config, a run directory in use or without a readable checkpoint, a
config that does not fit in memory, or a run's file that cannot be written; 128 + the signal number when SIGTERM
or SIGINT stopped the run with a checkpoint."""

from __future__ import annotations

import errno
import logging
import os
import sys

import hydra
from hydra.core.hydra_config import HydraConfig

from agents.host import settings

settings.register()


@hydra.main(config_path=settings.CONFIG_DIR, config_name="config", version_base="1.3")
def _main(cfg) -> None:
    logging.getLogger("jax").setLevel(logging.WARNING)  # Hydra's INFO level would print JAX's backend probing
    from agents.host.rundir.config import choose_run, remove_if_empty

    job_dir = HydraConfig.get().runtime.output_dir
    try:
        overrides = HydraConfig.get().overrides.task
        named, explicit = settings.named_keys(overrides), settings.explicit_keys(overrides)
        run_cfg, run_dir, resuming = choose_run(settings.from_hydra(cfg), job_dir, named, explicit)
        from agents.host.program import resolve_devices

        devices = resolve_devices(run_cfg)  # once per command: a setting that cannot be split is told here
    except ValueError as e:
        remove_if_empty(job_dir)
        settings.exit_config_error(str(e))
    if os.path.abspath(run_dir) != os.path.abspath(job_dir):
        remove_if_empty(job_dir)
    from agents.errors import UsageError
    from agents.host.rundir import lock as run_lock
    from agents.host.rundir.files import RunWriteError
    from agents.host.rundir.metrics import is_complete, tee

    try:
        if resuming and is_complete(run_dir, run_cfg.train.total_env_steps):
            with tee(sys.stdout, os.path.join(run_dir, "train.log")) as stream:
                print(
                    f"done: {run_dir} is already complete; nothing to train (summary in {run_dir}/summary.json)",
                    file=stream,
                    flush=True,
                )
            return
        with run_lock.held(run_dir), tee(sys.stdout, os.path.join(run_dir, "train.log")) as stream:
            _train(run_cfg, run_dir, resuming, stream, devices)
    except UsageError as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        sys.exit(2)
    except RunWriteError as e:
        print(f"error: {e}", file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(2)  # without the teardown: TensorBoard's and orbax's writers would retry what they could not write


def _train(run_cfg, run_dir: str, resuming: bool, stream, devices) -> None:
    """Train (or continue) the run, and exit as a signal would where one stopped it."""
    from agents.host import compile as compilation
    from agents.host.runner import run

    print(f"run directory: {run_dir}", file=stream, flush=True)
    compilation.enable_cache(run_cfg.compile_cache, stream=stream)
    try:
        summary = run(run_cfg, run_dir, resume=resuming, stream=stream, devices=devices)
    except KeyboardInterrupt:  # Ctrl-C before the first chunk (compile, prefill): nothing to save yet
        print(
            f"interrupted before the first chunk; nothing was trained. Start again with the same command"
            f"{f' (resume={run_dir} continues from its last checkpoint)' if resuming else ''}.",
            file=sys.stderr,
            flush=True,
        )
        stream.flush()
        os._exit(130)  # without the interpreter's teardown, which XLA's compile threads can crash
    if summary["stopped_by"] in ("SIGTERM", "SIGINT"):
        import signal

        sys.exit(128 + signal.Signals[summary["stopped_by"]])


# a run directory that cannot be made or locked: a full disk, a read-only directory, no permission
WRITE_ERRNOS = (errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM)


def main(argv=None) -> None:
    """The train command on ``argv`` (default: sys.argv[1:]); a bad one is one ``config error:`` line, exit code 2."""
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra's own composition errors reach the except below
    try:
        _main()
    except Exception as e:  # noqa: BLE001 - only Hydra's and OmegaConf's errors are told as config errors
        message = settings.hydra_error(e)  # first: a missing group choice is an OSError too
        if message is not None:
            settings.exit_config_error(message)
        if isinstance(e, OSError) and e.filename is not None and e.errno in WRITE_ERRNOS:
            print(f"error: {e.filename}: {e.strerror}", file=sys.stderr, flush=True)  # Hydra's job directory, the lock
            sys.exit(2)
        raise
