# BlockStack on fresh seeds: the paper's question without selection bias. variance_sac's defaults (two critics,
# eq. 11, λ 0.2) were chosen on seeds 1-3 of the curious_sac study and reported on seeds 1-5; this study judges
# them on seeds never used for BlockStack before (101-108), declared before its first run.
#   python experiments/run_study.py block_stack_fresh --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py block_stack_fresh --tracking-uri none          # tables and curves from the exports
#
# Primary comparison (the only one that decides the verdict): final test success (20 episodes after 200,000 env
# steps) of `variance_sac` against `sac`, 8 seeds each, both at the defaults a user gets from
# `python experiment/train.py algorithm=<plugin> env=BlockStack`: the IQM difference with its 95 % bootstrap
# interval and an exact two-sided Mann-Whitney U test. "Better" means the interval excludes 0.
# Secondary comparisons (reported, counted as further comparisons, never the verdict):
#   - `no-bonus` (eq. 11 without λ·S, the entropy term still scaled by 1 - λ) against `sac`, seeds 101-105:
#     does the entropy scaling alone move SAC?
#   - `variance_sac` against `no-bonus` on seeds 101-105: does the bonus add anything to the scaling?
# Seeds of different configurations are not paired: runs diverge after the first update.
# The settings of ideas/conf/env/BlockStack.yaml and of the plugins' defaults on the day of the declaration are
# pinned below, so that a later change of a default cannot mix into these runs.
name: block_stack_fresh
seeds: [101, 102, 103, 104, 105, 106, 107, 108]
threshold: 0.8
common:
  env.n_blocks: 1
  env.gripper_goal: above
  n_epochs: 40
  epoch_steps: 5000         # 200,000 env steps (fp32 beside a second run: ~1 h on a Xeon with AVX-512 BF16, 2.5-3 h on a Xeon @ 2.00 GHz without it)
  eval_episodes: 20
  precision: fp32
  algorithm.gamma: 0.98
  algorithm.batch_size: 512
  algorithm.updates_per_step: 0.5
  algorithm.random_eps: 0.3
  algorithm.her_priority: energy
  algorithm.n_step: 1
  algorithm.n_critics: 2
  algorithm.hidden: [256, 256, 256]
  algorithm.clip_target: false
environments:
  BlockStack:
    seeds_per_configuration:
      no-bonus: [101, 102, 103, 104, 105]
panels:
  "BlockStack on fresh seeds: SAC, variance SAC's defaults and eq. (11) without the bonus": [sac, variance_sac, no-bonus]
reference: sac
# The comparisons above, as the report makes them (one table row each, counted in its note of comparisons made).
comparisons:
  primary: {configuration: variance_sac, reference: sac}
  secondary:
    - {configuration: no-bonus, reference: sac}
    - {configuration: variance_sac, reference: no-bonus, seeds: [101, 102, 103, 104, 105]}
configurations:
  sac:          {algorithm: sac}
  variance_sac: {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.2, algorithm.bonus: true}
  no-bonus:     {algorithm: variance_sac, algorithm.target: eq11, algorithm.lam: 0.2, algorithm.bonus: false}
