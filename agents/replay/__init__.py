"""The device-side training loop: replay buffer, HER, the chunked loop and its data-parallel form."""
