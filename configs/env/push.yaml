# @package env
# FrankaPush: push a 4 cm, 1 kg cube to a goal on the floor (the report's FrankaPushSparse-v0).
# The env keys, with their defaults (written once, in mjx_push/config.py EnvConfig) and units:
#   reward_type: sparse          sparse (0 / -1) | dense (-distance)
#   distance_threshold: 0.05     success radius, m
#   episode_length: 50           control steps per episode
#   terminate_on_success: true   end the episode when the goal is reached
#   action_scale: 0.05           m of mocap displacement per unit action
#   dynamics: null               report | fast; null = the task's own (push: report; docs/ENV.md)
#   timestep: null               physics step, s; null = the dynamics' own (report 0.008, fast 0.01)
#   n_substeps: null             physics steps per control step; null = the dynamics' own (report 40, fast 4)
#   solver_iterations: 4         Newton iterations per physics step
#   ls_iterations: 6             line-search iterations per Newton iteration
# e.g. python train.py env.dynamics=fast env.n_substeps=8
task: push
