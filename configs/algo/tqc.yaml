# @package agent
# Truncated Quantile Critics (report eqs. 12-14), Table 1 settings.
algo: tqc
hidden_sizes: [256, 256, 256]  # MLP units, actor and critics
actor_lr: 0.001                # Adam learning rate, actor
critic_lr: 0.001               # Adam learning rate, critics
alpha_lr: 0.001                # Adam learning rate, entropy coefficient
gamma: 0.95                    # discount
tau: 0.05                      # Polyak coefficient for target networks
n_critics: 2                   # N distributional critics
n_quantiles: 25                # M quantiles per critic
top_quantiles_to_drop: 2       # dropped per critic from the pooled target atoms
init_alpha: 1.0                # initial entropy coefficient (auto-tuned)
target_entropy: null           # null -> -action_dim
exploration_noise: 0.0         # Gaussian action noise added to training actions
log_std_min: -20.0             # lower clip of the actor's log std
log_std_max: 2.0               # upper clip of the actor's log std
huber_kappa: 1.0               # quantile Huber threshold, return units
