"""The training loop (``loop.make_train``: rollouts, buffer, HER and gradient steps in one compiled chunk) and its
data-parallel form over devices (``parallel``)."""
