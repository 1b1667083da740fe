# @package env
# FrankaSlide (issue 9): strike a 1 kg puck on a friction-0.04 floor to a goal 0.4 m farther out,
# beyond the arm's reach. Scene, sampling and the reach guard: mjx_push/push.py (SLIDE), docs/ENV.md.
task: slide
reward_type: sparse            # sparse (0 / -1) | dense (-distance)
distance_threshold: 0.05       # success radius, m
episode_length: 50             # control steps
terminate_on_success: true     # end the episode on success
action_scale: 0.05             # m of mocap displacement per unit action
