# @package _global_
# GPU scale: 1024 envs, batch 4096, 16 gradient steps per vector env step (update-to-data 1/64);
# its runs: docs/RESULTS.md.
train:
  num_envs: 1024
  num_seeds: 1
  total_env_steps: 1638400
  batch_size: 4096
  buffer_size: 2000000
  learning_starts: 51200
  updates_per_env_step: 0.015625
  eval_every: 51200
  eval_episodes: 256
