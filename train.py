"""Train DDPG / SAC / TQC with in-graph HER on FrankaPush.

    python train.py algo=sac
    python train.py algo=tqc preset=cpu_smoke
    python train.py -m algo=ddpg,sac,tqc seed=0,1,2
    python train.py resume=runs/<run dir>      # continue from its last checkpoint
    python train.py -m hydra/launcher=submitit_slurm resume=auto ...   # a cluster sweep that survives requeues
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys

from mjx_push import xla_flags

xla_flags.configure()  # before JAX starts its backends (see mjx_push/xla_flags.py)

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig  # noqa: E402


CONFIG_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "configs")


def _what_to_run(cfg: DictConfig, resume):
    """(Config, run dir, resuming) for resume=null (a new run; refused in a directory that already
    holds one, so nothing is overwritten), resume=<run dir> (continue that run with its own config;
    refused when the command line also gives settings that differ from it) and resume=auto
    (continue the run in this job's own directory if there is one, e.g. after a cluster requeue,
    and only with the same settings; else start it there)."""
    from agents.host.settings import config_differences, from_hydra, holds_run, load_run_config, with_host_settings

    given = from_hydra(cfg)
    if resume and resume != "auto":
        stored = with_host_settings(load_run_config(resume, key="resume"), given)
        diff = config_differences(given, stored, only=_named_settings())
        if diff:
            raise ValueError(f"resume={resume} continues that run with its stored settings, but the command line also "
                             f"gives other ones ({'; '.join(diff)}); drop them, or start a new run with them in "
                             f"another directory")
        return stored, resume, True
    run_dir = HydraConfig.get().runtime.output_dir
    if not holds_run(run_dir):
        return given, run_dir, False
    if resume == "auto":
        stored = with_host_settings(load_run_config(run_dir), given)
        diff = config_differences(given, stored)
        if diff:
            raise ValueError(f"resume=auto: {run_dir} holds a run started with other settings ({'; '.join(diff)}); "
                             f"pass the same overrides, or continue that run as it was with resume={run_dir}")
        return stored, run_dir, True
    raise ValueError(f"{run_dir} already holds a run (its config.json): a new run there would overwrite its files. "
                     f"Continue it with resume={run_dir} (its own stored settings) or resume=auto (only with the "
                     f"same settings), or start the new run in another directory (hydra.run.dir=...)")


def _named_settings() -> set:
    """The dotted keys of the settings this command line names: its own dotted keys, and for
    algo=/env=/preset= the keys that choice sets (the rest of the composed config is defaults)."""
    from agents.host import overrides

    named = set()
    for key, value in overrides.plain(HydraConfig.get().overrides.task):
        if key == "algo":
            named.add("agent.algo")
        elif key == "env":
            named.add("env.task")
        elif key == "preset":
            named |= overrides.keys_set_by(os.path.join(CONFIG_DIR, "preset", f"{value}.yaml"))
        else:
            named.add(key)
    return named


def _is_complete(run_dir: str) -> bool:
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            return bool(json.load(f).get("complete"))
    except (OSError, ValueError):
        return False


def _remove_if_empty(path: str) -> None:
    """Remove a run directory Hydra made for this command when nothing but its own records
    (.hydra/, train.log) went into it (a refused config, or resume=<another dir>)."""
    from agents.host.settings import holds_run

    if os.path.isdir(path) and not holds_run(path) and set(os.listdir(path)) <= {".hydra", "train.log"}:
        shutil.rmtree(path, ignore_errors=True)


class _Tee:
    """Progress to the terminal and, appended, to <run dir>/train.log."""

    def __init__(self, stream, path: str):
        self.stream, self.file = stream, open(path, "a")

    def write(self, s):
        self.stream.write(s)
        self.file.write(s)

    def flush(self):
        self.stream.flush()
        self.file.flush()


@hydra.main(config_path="configs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    import logging

    # Hydra logs at INFO, which would print JAX's backend probing ("Unable to initialize backend
    # 'tpu' ... libtpu.so") on every run without a TPU; JAX's warnings still show.
    logging.getLogger("jax").setLevel(logging.WARNING)

    resume = cfg.get("resume")
    hydra_dir = HydraConfig.get().runtime.output_dir
    try:
        run_cfg, run_dir, resuming = _what_to_run(cfg, resume)  # settings checked before JAX is imported
        from agents.host.program import resolve_devices

        resolve_devices(run_cfg)  # device count and divisibility, before any compile
    except ValueError as e:  # before any compile
        _remove_if_empty(hydra_dir)
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)
    if os.path.abspath(run_dir) != os.path.abspath(hydra_dir):
        _remove_if_empty(hydra_dir)  # resume=<dir>: the run's own directory gets the records
    if resuming and _is_complete(run_dir):
        msg = f"done: {run_dir} is already complete; nothing to train (summary in {run_dir}/summary.json)"
        print(msg, flush=True)
        with open(os.path.join(run_dir, "train.log"), "a") as f:  # where a launcher looks for the last word
            f.write(msg + "\n")
        return
    from agents.host import run_lock

    lock = contextlib.ExitStack()
    try:
        lock.enter_context(run_lock.held(run_dir))  # one training process per run directory
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    with lock:
        _train(run_cfg, run_dir, resuming)


def _train(run_cfg, run_dir: str, resuming: bool) -> None:
    """Train (or continue) the run in ``run_dir``, whose lock the caller holds; print the outcome and
    exit as a signal would when one stopped it."""
    from agents.host import compile_cache
    from agents.host.runner import run

    print(f"run directory: {run_dir}", flush=True)
    stream = _Tee(sys.stdout, os.path.join(run_dir, "train.log"))
    compile_cache.enable(run_cfg.compile_cache, stream=stream)
    from agents.errors import UsageError

    try:
        summary = run(run_cfg, run_dir, resume=resuming, stream=stream)
    except UsageError as e:  # e.g. no checkpoint of the run can be read
        print(f"error: {e}", file=stream, flush=True)
        sys.exit(2)
    except KeyboardInterrupt:  # Ctrl-C before training started (compile, prefill): nothing to save yet
        print(f"interrupted before the first chunk; nothing was trained. Start again with the same command"
              f"{'' if not resuming else f' (resume={run_dir} continues from its last checkpoint)'}.",
              file=sys.stderr, flush=True)
        stream.flush()
        # At once, without the interpreter's teardown: with a compile cut short, XLA's threads can
        # crash it (agents.table2 saw exit -11 after this line), and there is nothing to save.
        os._exit(130)
    by_signal = summary["stopped_by"] in ("SIGTERM", "SIGINT")  # checkpointed and resumable, not finished
    if summary["final_eval_success_mean"] is None:  # no chunk ran (e.g. nothing left to resume)
        print(f"done: nothing to train; summary in {run_dir}/summary.json", file=stream, flush=True)
        return
    print(
        f"{'stopped' if by_signal else 'done'}: final eval success {summary['final_eval_success_mean']:.3f} "
        f"(+- {summary['final_eval_success_std']:.3f} over {summary['num_seeds']} seed(s)) "
        f"after {summary['env_steps']:,} env steps in {summary['wall_s']:.0f}s; summary in {run_dir}/summary.json",
        file=stream, flush=True,
    )
    if summary["sweep"]:
        for label, g in summary["final_eval_success_by_group"].items():
            print(f"  {label}: final eval success {g['mean']:.3f} (+- {g['std']:.3f}) over seeds {g['seeds']}",
                  file=stream, flush=True)
    if by_signal:  # exit as the signal would
        import signal

        sys.exit(128 + int(getattr(signal, summary["stopped_by"])))


from agents.config import register  # noqa: E402

register()  # the structured config "schema" that configs/config.yaml starts from

if __name__ == "__main__":
    from agents.host.overrides import check, integral_ints

    sys.argv[1:] = integral_ints(sys.argv[1:])  # train.buffer_size=1e6 means 1000000
    error = check(sys.argv[1:], CONFIG_DIR)  # misspelled keys, unknown choices: before Hydra makes a run dir
    if error:
        print(f"config error: {error}", file=sys.stderr)
        sys.exit(2)
    main()
