# @package agent
# Truncated Quantile Critics (report eqs. 12-14) at Table 1 settings: the defaults of
# agents/config.py AgentConfig (2 critics x 25 quantiles, 2 dropped per critic, kappa 1).
algo: tqc
