"""The training loop (``loop.make_train``: rollouts, buffer, HER and gradient steps in one compiled chunk) and the
loop over seeds on a device set (``parallel``: vmapped on one device, data-parallel over several)."""
