# @package agent
# Deep Deterministic Policy Gradient (report eqs. 5-8) at Table 1 settings: the defaults of
# agents/config.py AgentConfig (exploration noise null = DDPG's 0.2).
algo: ddpg
