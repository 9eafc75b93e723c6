# Soft Actor-Critic + HER (ideas/algorithms/sac.py declares types, ranges and help).
name: sac
plugin: null          # or module:Class of a plugin outside ideas/algorithms
n_critics: 2
gamma: 0.95
tau: 0.05
actor_lr: 0.001
critic_lr: 0.001
alpha_lr: 0.001
alpha: 0.1
learn_alpha: true
hidden: [256, 256, 256]
batch_size: 256
buffer_size: 1000000
her_k: 4
her_priority: uniform   # uniform | energy (replay episodes whose achieved goals gained energy)
n_step: 1            # reward steps per replayed transition before it bootstraps (n-step returns)
updates_per_step: 1.0
norm_clip: 5.0
random_eps: 0.0       # probability of a uniformly random rollout action (exploration)
clip_target: false    # clip TD targets to [r_min/(1-γ), r_max/(1-γ)], the discounted return's range
