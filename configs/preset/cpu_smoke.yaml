# @package _global_
# A CPU smoke run: tiny networks and batches, a couple of chunks. Checks the pipeline, not learning.
agent:
  hidden_sizes: [32, 32]
train:
  num_envs: 4
  total_env_steps: 800
  batch_size: 32
  buffer_size: 4000
  learning_starts: 200
  eval_every: 200
  eval_episodes: 4
