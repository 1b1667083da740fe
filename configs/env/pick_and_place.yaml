# @package env
# FrankaPickAndPlace (the report env's FrankaPickAndPlaceSparse-v0): grasp the 0.1 kg cube and carry it
# to a goal, 70 % of them up to 0.2 m above the surface; 4-D action (ee 3 + finger width 1), 19-D
# observation (finger width at index 6); the report dynamics. Scene, fingers and sampling: docs/ENV.md.
# The env keys and their units: mjx_push/config.py EnvConfig.
task: pick_and_place
