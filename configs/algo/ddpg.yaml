# @package agent
# Deep Deterministic Policy Gradient (report eqs. 5-8), Table 1 settings.
algo: ddpg
hidden_sizes: [256, 256, 256]  # MLP units, actor and critic
actor_lr: 0.001                # Adam learning rate, actor
critic_lr: 0.001               # Adam learning rate, critic
gamma: 0.95                    # discount
tau: 0.05                      # Polyak coefficient for target networks
exploration_noise: 0.2         # Gaussian action noise sigma (eq. 8)
