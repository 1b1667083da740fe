# @package agent
# Soft Actor-Critic (report eqs. 9-11) at Table 1 settings: the defaults of agents/config.py
# AgentConfig (twin critics, alpha auto-tuned from 1.0, target entropy -action_size, no extra action
# noise; Table 1 lists N(0, 0.2^2) for SAC as well: agent.exploration_noise=0.2).
algo: sac
