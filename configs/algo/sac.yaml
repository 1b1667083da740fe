# @package agent
# Soft Actor-Critic (report eqs. 9-11), Table 1 settings.
algo: sac
hidden_sizes: [256, 256, 256]  # MLP units, actor and critics
actor_lr: 0.001                # Adam learning rate, actor
critic_lr: 0.001               # Adam learning rate, critics
alpha_lr: 0.001                # Adam learning rate, entropy coefficient
gamma: 0.95                    # discount
tau: 0.05                      # Polyak coefficient for target networks
n_critics: 2                   # twin critics (clipped double Q)
init_alpha: 1.0                # initial entropy coefficient (auto-tuned)
target_entropy: null           # null -> -action_dim
exploration_noise: 0.0         # Gaussian action noise added to training actions (Table 1 lists 0.2 for SAC too)
log_std_min: -20.0             # lower clip of the actor's log std
log_std_max: 2.0               # upper clip of the actor's log std
