# @package env
# FrankaSlide: strike a 1 kg puck on a friction-0.04 floor to a goal 0.4 m farther out, beyond the
# arm's reach; fast dynamics. Scene, sampling and the reach guard: mjx_push/push.py (SLIDE), docs/ENV.md.
# The env keys and their units: configs/env/push.yaml.
task: slide
