# Defaults reproduce the report's Table 1. Override on the command line: python train.py algo=tqc train.num_envs=64
defaults:
  - _self_
  - algo: sac          # ddpg | sac | tqc (configs/algo/)
  - env: push          # push | slide | pick_and_place | point (configs/env/)
  - preset: none       # none | cpu_smoke | gpu_fast (configs/preset/)

seed: 0                # base PRNG seed; vmapped seed i uses fold_in(PRNGKey(seed), i)
run_name: ""           # free-form label stored with the run
out_dir: runs          # where run directories go
tensorboard: true      # write TensorBoard event files under <run dir>/tb
compile_cache: "${oc.env:MJX_PUSH_COMPILE_CACHE,'~/.cache/mjx-push/jax'}"  # JAX's persistent compilation cache:
                       # a rerun / resume / sweep job with the same shapes reads its programs from here instead
                       # of compiling them again (agents/compile_cache.py); null = off
wandb:
  enabled: false       # log to Weights & Biases too (needs `pip install wandb`)
  mode: offline        # offline (files under <run dir>/wandb; `wandb sync` later) | online | disabled
  project: mjx-push    # W&B project name
resume: null           # a run directory to continue from its last checkpoint (uses that run's config), or
                       # auto: continue the run already in this job's own directory (same settings only;
                       # for cluster requeues; needs a fixed hydra.run.dir or a multirun job dir, since the
                       # default run dir is time-stamped), else start one there. null refuses a directory
                       # holding a run. (A run dir literally named auto: resume=./auto)
sweep:                 # per-seed values, vmapped in one program (agents/sweep.py): null = not swept,
                       # else a list of train.num_seeds values, e.g. sweep.n_sampled_goal=[4,4,0,0]
  n_sampled_goal: null # HER relabels per real transition; 0 = no relabeling (no HER) for that seed
  actor_lr: null
  critic_lr: null
  alpha_lr: null       # SAC/TQC only
  gamma: null
  tau: null
  exploration_noise: null  # Gaussian action noise added to training actions

agent:                 # settings every algorithm reads; configs/algo/<algo>.yaml sets the rest (agents/types.py)
  max_grad_norm: null  # global-norm gradient clip per optimizer; null = off
  policy_delay: 1      # critic updates per actor (and alpha) update
  normalize_obs: true  # normalise agent inputs with running mean/std
  obs_clip: 200.0      # raw inputs clipped to +-obs_clip before statistics and normalisation
  norm_clip: 5.0       # normalised inputs clipped to +-norm_clip (std units)
  norm_eps: 0.01       # floor on the running std, input units
  flat_optimizer: false  # Adam over all parameters as one flat vector: CPU +5%, H100 3-5% slower; checkpoints not interchangeable

checkpoint:
  every_chunks: 10     # save after every N chunks (evaluations) and at the end; 0 = only at the end
  keep: 3              # checkpoints kept
  save_buffer: true    # include replay buffer and env states (exact resume; larger files)

train:
  num_envs: 16                 # environments stepped in parallel per seed
  num_seeds: 1                 # independent agents trained in one program (vmapped)
  total_env_steps: 500000      # env transitions per seed (Table 1: 5e5)
  batch_size: 512              # transitions per gradient step (Table 1)
  buffer_size: 1000000         # replay capacity per seed, transitions (Table 1: 1e6)
  learning_starts: 1000        # random-action transitions before learning
  updates_per_env_step: 1.0    # gradient steps per env transition (Table 1: 1)
  eval_every: 2000             # env steps per seed between evaluations (Table 1: 2000)
  eval_episodes: 100           # deterministic evaluation episodes
  her_strategy: future         # future | final | episode | none
  n_sampled_goal: 4            # HER relabels per real transition (Table 1: 4; relabel prob 0.8)
  num_devices: 1               # devices to train data-parallel over; 0 = all local devices
  update_unroll: 1             # gradient steps per iteration of the compiled update loop (speed only)
  matmul_precision: default    # float32 matmuls: default (GPU: TF32) | bfloat16 | tensorfloat32 | float32
  update_metrics: mean         # mean: metrics of every gradient step | last: of the last one per env step (fewer ops)
  eval_in_chunk: false         # evaluate each policy during the next chunk, its eval envs stepped together with the
                               # training envs (one env.step call: nearly free at small GPU batches); its log line
                               # comes one chunk later. Same episodes and keys as after the chunk (agents/loop.py)

hydra:
  run:
    dir: ${out_dir}/${now:%Y-%m-%d_%H-%M-%S}_${agent.algo}_${env.task}_s${seed}
  sweep:
    dir: ${out_dir}/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${agent.algo}_${env.task}_s${seed}
  job:
    chdir: false
