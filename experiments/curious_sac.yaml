# The study of "Curious Learning with Multiple Soft Actor-Critics": SAC against variance-driven SAC,
# four critics each, λ ∈ {0.05, 0.1, 0.2, 0.5}, both TD targets (eq. 10 and eq. 11), five seeds.
#   python experiments/run_study.py curious_sac --env FetchReach
#   python experiments/report.py curious_sac
name: curious_sac
seeds: [1, 2, 3, 4, 5]
threshold: 0.9              # the report's "env steps to 0.9 test success"
common:
  eval_episodes: 20
  algorithm.n_critics: 4
environments:
  FetchReach:
    n_epochs: 10
    epoch_steps: 300        # 3,000 env steps, evaluated every 300
    env.max_episode_steps: 50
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
