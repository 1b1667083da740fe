# @package env
# FrankaSlide: strike a 1 kg puck on a friction-0.04 floor to a goal 0.4 m farther out, beyond the
# arm's reach; fast dynamics. Scene, sampling and the reach guard: docs/ENV.md.
# The env keys and their units: mjx_push/config.py EnvConfig.
task: slide
