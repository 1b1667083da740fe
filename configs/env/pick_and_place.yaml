# @package env
# FrankaPickAndPlace (issue 9): grasp the 1 kg cube and carry it to a goal, 70 % of them up to 0.2 m
# above the surface. 4-D action (ee 3 + finger width 1), 19-D observation (finger width at index 6).
# Scene, fingers, weld and sampling: mjx_push/push.py (PICK_AND_PLACE), docs/ENV.md.
task: pick_and_place
reward_type: sparse            # sparse (0 / -1) | dense (-distance)
distance_threshold: 0.05       # success radius, m
episode_length: 50             # control steps
terminate_on_success: true     # end the episode on success
action_scale: 0.05             # m of mocap displacement per unit action
