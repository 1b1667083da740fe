"""DDPG, SAC and TQC with in-graph HER for the mjx_push tasks, in layers that import only downwards:

    agents.config       every setting (one frozen dataclass tree), its checks and derived values
    agents.algos        the agents: networks, normaliser, the shared actor-critic update, losses
    agents.replay       the device-side loop: replay buffer, HER, chunks, data parallelism
    agents.host         the program builder, the runner, the run directory, the config's sources
    agents.tools        evaluate, export, video, plot, benchmark, profile_update, table2

``mjx-push <command>`` (``python -m agents <command>`` uninstalled: __main__.py) runs the train command
(agents.train) or a tool.
"""
