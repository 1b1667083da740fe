"""DDPG, SAC and TQC with in-graph HER for the mjx_push tasks, in layers that import only downwards: config,
algos, replay, host, tools (docs/ARCHITECTURE.md). ``mjx-push <command>`` (__main__.py) runs them."""
