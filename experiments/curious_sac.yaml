# The study of "Curious Learning with Multiple Soft Actor-Critics": SAC against variance-driven SAC,
# λ ∈ {0.05, 0.1, 0.2, 0.5}, both TD targets (eq. 10 and eq. 11), five seeds. Four critics each (the paper's
# number) on FetchReach; two on BlockStack and AntReach, where the minimum of four target critics did not learn
# in the budget that two learn in (sac-4critics on AntReach, eq10-lam0.1-4critics on BlockStack;
# experiments/results/RESULTS.md).
#   python experiments/run_study.py curious_sac --env FetchReach
#   python experiments/report.py curious_sac
# BlockStack runs at its default budget (24 runs of ~1 h for the λ screen with two critics in fp32: several
# sessions, two at a time;
#   python experiments/run_study.py curious_sac --env BlockStack --tracking-uri <store>
# exports each finished run, so the study grows across machines). AntReach runs its default task at its default
# budget (0.4 s control period, gear 30: docs/tuning.md), ~30 min per two-critic run beside a second run.
name: curious_sac
seeds: [1, 2, 3, 4, 5]
reuses: [screen]            # its BlockStack fp32 runs of the defaults are this study's sac there (same settings)
threshold: 0.8              # the report's "env steps to 0.8 test success" (the hard tasks' target)
environments:
  FetchReach:
    algorithm.n_critics: 4
    n_epochs: 10
    epoch_steps: 200        # 2,000 env steps, evaluated every 200
    eval_episodes: 20
    configurations: [sac, eq10-lam0.05, eq10-lam0.1, eq10-lam0.2, eq10-lam0.5,
                     eq11-lam0.05, eq11-lam0.1, eq11-lam0.2, eq11-lam0.5]
  BlockStack:               # the default task and budget, with the settings of ideas/conf/env/BlockStack.yaml pinned
    algorithm.n_critics: 2
    env.n_blocks: 1
    env.gripper_goal: above
    n_epochs: 40
    epoch_steps: 5000       # 200,000 env steps (fp32 beside a second run: ~1 h with 2 critics, ~1.6 h with 4)
    eval_episodes: 20
    precision: fp32
    algorithm.gamma: 0.98
    algorithm.batch_size: 512
    algorithm.updates_per_step: 0.5
    algorithm.random_eps: 0.3
    algorithm.her_priority: energy
    algorithm.n_step: 1
    # eq10-lam0.1-4critics: the paper's settings (four critics, eq. 10, λ 0.1), one seed to show they miss
    configurations: [sac, eq10-lam0.05, eq10-lam0.1, eq10-lam0.2, eq10-lam0.5, eq11-lam0.05, eq11-lam0.2, eq11-lam0.5,
                     eq10-lam0.1-4critics]
    seeds: [1, 2, 3]        # the λ screen; then seeds: [1, 2, 3, 4, 5] for sac and the best λ of each target,
                            # seeds_per_configuration keeping the others at [1, 2, 3]
    seeds_per_configuration:
      sac: [1, 2, 3, 4, 5]       # the screen study's fp32 runs of the defaults (reuses)
      eq11-lam0.2: [1, 2, 3, 4, 5]  # the one configuration at 0.8 on all of seeds 1-3; seeds 4-5 before the screen ends
      eq10-lam0.5: [1, 2, 3, 4, 5]  # eq. (10)'s best λ by final IQM over seeds 1-3 (0.62; λ 0.2 0.47, λ 0.1 and 0.05 lower)
      eq10-lam0.1-4critics: [1]  # 0.20 at 200,000 (held out 0.10), the block moved in 2 % of episodes
  AntReach:                 # the default task and budget, with the settings of ideas/conf/env/AntReach.yaml pinned
    algorithm.n_critics: 2
    env.goal_range: 6.5
    env.start_range: 6.0
    env.min_start_distance: 8.0
    env.distance_threshold: 0.4
    env.frame_skip: 40
    env.motor_gear: 30.0
    env.max_episode_steps: 500
    n_epochs: 15
    epoch_steps: 10000      # 150,000 env steps
    eval_episodes: 20
    algorithm.gamma: 0.98
    algorithm.batch_size: 512
    algorithm.updates_per_step: 0.5
    algorithm.random_eps: 0.0
    algorithm.her_priority: uniform
    algorithm.n_step: 1
    # eq10-lam0.2 first; eq11-lam0.2, BlockStack's best at five seeds (IQM 0.82); sac-4critics: the paper's four
    configurations: [sac, eq10-lam0.2, eq11-lam0.2, sac-4critics]
    seeds: [1, 2, 3, 4, 5]
    seeds_per_configuration:
      sac-4critics: [1, 2]  # enough to show four critics miss the budget (0.10, 0.25 against two's 0.85-1.00)
panels:                     # the report's learning-curve panels, SAC in both as the reference
  "TD target eq. (10)": [sac, eq10-lam0.05, eq10-lam0.1, eq10-lam0.2, eq10-lam0.5]
  "TD target eq. (11)": [sac, eq11-lam0.05, eq11-lam0.1, eq11-lam0.2, eq11-lam0.5]
configurations:
  sac:            {algorithm: sac}
  sac-4critics:   {algorithm: sac, algorithm.n_critics: 4}
  eq10-lam0.05:   {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.05}
  eq10-lam0.1:    {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.1}
  eq10-lam0.1-4critics: {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.1, algorithm.n_critics: 4}
  eq10-lam0.2:    {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.2}
  eq10-lam0.5:    {algorithm: variance_sac, algorithm.target: eq10, algorithm.lam: 0.5}
  eq11-lam0.05:   {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.05}
  eq11-lam0.1:    {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.1}
  eq11-lam0.2:    {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.2}
  eq11-lam0.5:    {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.5}
