"""The host layer: the program builder, the run loop, the run directory and the config's sources."""
