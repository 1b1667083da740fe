"""Train DDPG / SAC / TQC with in-graph HER on FrankaPush.

    python train.py algo=sac
    python train.py algo=tqc preset=cpu_smoke
    python train.py -m algo=ddpg,sac,tqc seed=0,1,2
    python train.py resume=runs/<run dir>      # continue from its last checkpoint
"""

from __future__ import annotations

import sys

from mjx_push import xla_flags

xla_flags.configure()  # before JAX starts its backends (see mjx_push/xla_flags.py)

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402


@hydra.main(config_path="configs", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from agents.run_config import config_from_hydra, load_run_config, resolve_devices

    resume = cfg.get("resume")
    try:
        if resume:  # continue that run with the config it was started with
            run_cfg, run_dir = load_run_config(resume), resume
        else:
            run_cfg, run_dir = config_from_hydra(OmegaConf.to_container(cfg, resolve=True)), HydraConfig.get().runtime.output_dir
        resolve_devices(run_cfg.train)  # device count and divisibility, before any compile
    except ValueError as e:  # before any compile
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)
    from agents.runner import run

    print(f"run directory: {run_dir}", flush=True)
    summary = run(run_cfg, run_dir, tensorboard=bool(cfg.get("tensorboard", True)), resume=bool(resume),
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
