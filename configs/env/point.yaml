# @package env
# PointReach: a 2-D point reaching a goal (a seconds-long sanity task for the learners).
task: point
distance_threshold: 0.1        # success radius
episode_length: 20             # control steps
action_scale: 0.15             # displacement per unit action
