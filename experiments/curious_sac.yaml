# The study of "Curious Learning with Multiple Soft Actor-Critics": SAC against variance-driven SAC,
# four critics each, λ ∈ {0.05, 0.1, 0.2, 0.5}, both TD targets (eq. 10 and eq. 11), five seeds.
#   python experiments/run_study.py curious_sac --env FetchReach
#   python experiments/report.py curious_sac
# BlockStack and AntReach cost 10-100x more per useful step; on a 2-core machine they run a subset
# (SAC against eq. 10 with λ = 0.2, three seeds) on the budget one session allows (~10 min per
# BlockStack run and ~6 min per AntReach run here, fp32, beside a FetchReach run on the other core).
name: curious_sac
seeds: [1, 2, 3, 4, 5]
threshold: 0.9              # the report's "env steps to 0.9 test success"
common:
  algorithm.n_critics: 4
environments:
  FetchReach:
    n_epochs: 10
    epoch_steps: 200        # 2,000 env steps, evaluated every 200
    eval_episodes: 20
  BlockStack:
    env.n_blocks: 1
    env.gripper_goal: above
    n_epochs: 6
    epoch_steps: 2500       # 15,000 env steps
    eval_episodes: 10
    algorithm.updates_per_step: 0.5
    configurations: [sac, eq10-lam0.2]
    seeds: [1, 2, 3]
  AntReach:                 # an easier variant: start and goal within ±2 m, at least 1 m apart
    env.goal_range: 2.0
    env.start_range: 2.0
    env.min_start_distance: 1.0
    n_epochs: 4
    epoch_steps: 2500       # 10,000 env steps (20 episodes of 500 steps)
    eval_episodes: 4
    algorithm.updates_per_step: 0.5
    configurations: [sac, eq10-lam0.2]
    seeds: [1, 2, 3]
panels:                     # the report's learning-curve panels, SAC in both as the reference
  "TD target eq. (10)": [sac, eq10-lam0.05, eq10-lam0.1, eq10-lam0.2, eq10-lam0.5]
  "TD target eq. (11)": [sac, eq11-lam0.05, eq11-lam0.1, eq11-lam0.2, eq11-lam0.5]
configurations:
  sac:            {algorithm: sac}
  eq10-lam0.05:   {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.05}
  eq10-lam0.1:    {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.1}
  eq10-lam0.2:    {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.2}
  eq10-lam0.5:    {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.5}
  eq11-lam0.05:   {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.05}
  eq11-lam0.1:    {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.1}
  eq11-lam0.2:    {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.2}
  eq11-lam0.5:    {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.5}
