"""A run's directory: its records (``metrics``), checkpoints (``checkpoint``), stored settings (``config``) and the
lock one process holds while it trains there (``lock``)."""
