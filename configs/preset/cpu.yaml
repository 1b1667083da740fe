# @package _global_
# Learn FrankaPush on a laptop CPU (report physics): 16 envs, batch 256, one gradient step per 4 env
# steps, [128, 128] networks, 32 evaluation episodes every 4,000 env steps, and the run ends once
# evaluation success holds at 92 % (two evaluations in a row, then train.stop_confirm_episodes=200
# other episodes). On 2 idle cores (the env on MuJoCo C, env.backend=auto) that is after 130-160k env
# steps, in 3-4.5 minutes, with a policy at 90.5-99 % of 200 other episodes: docs/RESULTS.md.
agent:
  hidden_sizes: [128, 128]
train:
  num_envs: 16
  total_env_steps: 400000
  batch_size: 256
  buffer_size: 400000
  learning_starts: 2000
  updates_per_env_step: 0.25
  eval_every: 4000
  eval_episodes: 32
  stop_at_success: 0.92
  stop_patience: 2
