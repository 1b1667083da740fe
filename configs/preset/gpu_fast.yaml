# @package _global_
# GPU scale: thousands of envs, big batches, several seeds in one program.
train:
  num_envs: 1024
  num_seeds: 1
  total_env_steps: 2000000
  batch_size: 4096
  buffer_size: 2000000
  learning_starts: 51200
  updates_per_env_step: 0.0625
  eval_every: 51200
  eval_episodes: 256
