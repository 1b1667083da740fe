"""The host layer: the program builder, the runner's loop, the run directory (config, metrics,
checkpoints, lock), the config's sources and the compile cache."""
