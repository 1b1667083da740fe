# @package env
# FrankaSlide (the report env's FrankaSlideSparse-v0): strike a 1 kg puck on a friction-0.04 floor to a
# goal beyond the arm's reach; the report dynamics at a 0.5 s control step. Scene and sampling: docs/ENV.md.
# The env keys and their units: mjx_push/config.py EnvConfig.
task: slide
