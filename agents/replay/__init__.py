"""The device-side training loop: the episode replay buffer, HER relabeling, the chunked loop and
its data-parallel form."""
