# @package _global_
# No preset: the schema's defaults (agents/config.py) with the algo/env groups.
