# FetchReach at today's defaults (3×64 layers since the time-to-success comparison of docs/tuning.md): the README's
# FetchReach rows measured again on seeds never used for FetchReach before (61-68), declared before its first run.
#   python experiments/run_study.py fetch_reach_defaults --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py fetch_reach_defaults --tracking-uri none          # tables and curves from the exports
#
# Primary comparison (the only one that decides the verdict): final test success (10 test episodes after 10,000
# env steps, the default budget) of `variance_sac` against `sac`, 8 seeds each, both at the defaults a user gets
# from `python experiment/train.py algorithm=<plugin> env=FetchReach`: the IQM difference with its 95 % bootstrap
# interval and an exact two-sided Mann-Whitney U test. "Better" means the interval excludes 0. Reported beside
# it, never the verdict: env steps and training seconds to the first evaluation at >= 0.9.
# Seeds of different configurations are not paired: runs diverge after the first update.
# The settings of ideas/conf/env/FetchReach.yaml and of the plugins' defaults on the day of the declaration are
# pinned below, so that a later change of a default cannot mix into these runs.
name: fetch_reach_defaults
seeds: [61, 62, 63, 64, 65, 66, 67, 68]
threshold: 0.9
common:
  n_epochs: 10
  epoch_steps: 1000         # 10,000 env steps, evaluated every 1,000
  eval_episodes: 10
  env.max_episode_steps: 50
  algorithm.gamma: 0.95
  algorithm.hidden: [64, 64, 64]
  algorithm.batch_size: 256
  algorithm.updates_per_step: 1.0
  algorithm.random_eps: 0.0
  algorithm.her_priority: uniform
  algorithm.n_step: 1
  algorithm.n_critics: 2
  algorithm.clip_target: false
environments:
  FetchReach: {}
reference: sac
comparisons:
  primary: {configuration: variance_sac, reference: sac}
configurations:
  sac:          {algorithm: sac}
  variance_sac: {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.2, algorithm.bonus: true}
