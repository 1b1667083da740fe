# @package env
# FrankaPush (DESIGN.md section 1); physics settings live in mjx_push/config.py.
task: push
reward_type: sparse            # sparse (0 / -1) | dense (-distance)
distance_threshold: 0.05       # success radius, m
episode_length: 50             # control steps
terminate_on_success: true     # end the episode on success
action_scale: 0.05             # m of mocap displacement per unit action
