# @package _global_
# No preset: the defaults of config.yaml and the algo/env groups.
