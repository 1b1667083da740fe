# Every setting, its default, range and meaning: the dataclasses of agents/config.py, whose defaults
# are the config "schema" (`python train.py --cfg job` prints them all). This file and the groups only
# choose and override. Override on the command line: python train.py algo=tqc train.num_envs=64
defaults:
  - schema
  - _self_
  - algo: sac          # ddpg | sac | tqc (configs/algo/)
  - env: push          # push | slide | pick_and_place | point (configs/env/)
  - preset: none       # none | cpu_smoke | cpu | gpu_fast (configs/preset/)

hydra:
  run:
    dir: ${out_dir}/${now:%Y-%m-%d_%H-%M-%S}_${agent.algo}_${env.task}_s${seed}
  sweep:
    dir: ${out_dir}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${agent.algo}_${env.task}_s${seed}
  job:
    chdir: false
  callbacks:
    check_jobs:  # every job's config is checked before Hydra makes a directory for any
      _target_: agents.host.settings.CheckJobs
