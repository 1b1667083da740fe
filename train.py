"""Train DDPG / SAC / TQC with in-graph HER on FrankaPush.

    python train.py algo=sac
    python train.py algo=tqc preset=cpu_smoke
    python train.py -m algo=ddpg,sac,tqc seed=0,1,2
    python train.py resume=runs/<run dir>      # continue from its last checkpoint
    python train.py -m hydra/launcher=submitit_slurm resume=auto ...   # a cluster sweep that survives requeues
"""

from __future__ import annotations

import sys

from mjx_push import xla_flags

xla_flags.configure()  # before JAX starts its backends (see mjx_push/xla_flags.py)

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402


def _what_to_run(cfg: DictConfig, resume):
    """(RunConfig, run dir, resuming) for resume=null (a new run; refused in a directory that already
    holds one, so nothing is overwritten), resume=<run dir> (continue that run with its own config)
    and resume=auto (continue the run in this job's own directory if there is one, e.g. after a
    cluster requeue, and only with the same settings; else start it there)."""
    from agents.run_config import config_differences, config_from_hydra, holds_run, load_run_config

    if resume and resume != "auto":
        return load_run_config(resume), resume, True
    run_dir = HydraConfig.get().runtime.output_dir
    given = config_from_hydra(OmegaConf.to_container(cfg, resolve=True))
    if not holds_run(run_dir):
        return given, run_dir, False
    if resume == "auto":
        stored = load_run_config(run_dir)
        diff = config_differences(given, stored)
        if diff:
            raise ValueError(f"resume=auto: {run_dir} holds a run started with other settings ({'; '.join(diff)}); "
                             f"pass the same overrides, or continue that run as it was with resume={run_dir}")
        return stored, run_dir, True
    raise ValueError(f"{run_dir} already holds a run (its config.json): a new run there would overwrite its files. "
                     f"Continue it with resume={run_dir} (its own stored settings) or resume=auto (only with the "
                     f"same settings), or start the new run in another directory (hydra.run.dir=...)")


@hydra.main(config_path="configs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from agents.run_config import resolve_devices

    resume = cfg.get("resume")
    try:
        run_cfg, run_dir, resuming = _what_to_run(cfg, resume)
        resolve_devices(run_cfg.train)  # device count and divisibility, before any compile
    except ValueError as e:  # before any compile
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)
    from agents.runner import run

    print(f"run directory: {run_dir}", flush=True)
    summary = run(run_cfg, run_dir, tensorboard=bool(cfg.get("tensorboard", True)), resume=resuming,
                  wandb=OmegaConf.to_container(cfg.wandb) if cfg.get("wandb") else None)
    if summary["final_eval_success_mean"] is None:  # no chunk ran (e.g. nothing left to resume)
        print(f"done: nothing to train; summary in {run_dir}/summary.json", flush=True)
        return
    print(
        f"{'stopped' if summary['stopped_by'] else 'done'}: final eval success {summary['final_eval_success_mean']:.3f} "
        f"(+- {summary['final_eval_success_std']:.3f} over {summary['num_seeds']} seed(s)) "
        f"after {summary['env_steps']:,} env steps in {summary['wall_s']:.0f}s; summary in {run_dir}/summary.json",
        flush=True,
    )
    if summary["sweep"]:
        for label, g in summary["final_eval_success_by_group"].items():
            print(f"  {label}: final eval success {g['mean']:.3f} (+- {g['std']:.3f}) over seeds {g['seeds']}", flush=True)
    if summary["stopped_by"]:  # checkpointed and resumable; not finished: exit as the signal would
        import signal

        sys.exit(128 + int(getattr(signal, summary["stopped_by"])))


if __name__ == "__main__":
    main()
