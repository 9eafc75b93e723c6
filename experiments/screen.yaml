# The screen behind BlockStack's per-environment defaults (docs/tuning.md): SAC (two critics; one critic with and
# without the TD-target clip; fp32 against bf16) and variance SAC (the paper's settings, its defaults then: four
# critics, eq. 10, λ 0.1) on the default task (one block, gripper 0.1 m above), 200,000 env steps (150,000 for the
# early uniform-replay run A).
#   python experiments/run_study.py screen --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py screen --tracking-uri none          # tables and curves from the exports
# Every setting the screen varies or relies on is pinned here, so a later change of the env's defaults cannot
# mix into these results. Runs started before `n_step` existed ran one-step returns; their MLflow params were
# given `algorithm.n_step: 1` afterwards, which is what they ran.
name: screen
seeds: [1, 2, 3]
threshold: 0.8
common:
  precision: auto           # bf16 on the Xeon every run here used; the fp32 configurations say so
  env.n_blocks: 1
  env.gripper_goal: above
  eval_episodes: 20
  epoch_steps: 5000
  algorithm.gamma: 0.98
  algorithm.batch_size: 512
  algorithm.updates_per_step: 0.5
  algorithm.random_eps: 0.3
  algorithm.hidden: [256, 256, 256]
environments:
  BlockStack:
    seeds_per_configuration:
      one-critic: [1]   # its Q-values diverged above the largest possible return (0): not worth two more seeds
      one-critic-clip: [1, 2, 3, 4, 5]  # the best configuration: two more seeds for the README's row
      fp32: [1, 2, 3, 4, 5]       # the defaults since session 8; seed 3 stopped at 155,000 in session 7 and was resumed
      one-critic-clip-fp32: [1, 3]  # seeds 1 and 3 against one-critic-clip's bf16 runs of the same seeds
      variance_sac-bf16: [1, 2, 3, 4, 5]  # can bf16's speed bring variance_sac's defaults to 0.8 within 30 minutes?
panels:
  "SAC and variance SAC on BlockStack (default task)": [uniform, energy, energy-3step, variance_sac, one-critic, one-critic-clip, fp32, one-critic-clip-fp32, variance_sac-bf16]
reference: energy          # the BlockStack defaults: every other configuration is compared with them
configurations:
  uniform:        {algorithm: sac, algorithm.her_priority: uniform, algorithm.n_step: 1}
  energy:         {algorithm: sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40}
  energy-3step:   {algorithm: sac, algorithm.her_priority: energy, algorithm.n_step: 3, n_epochs: 40}
  # variance_sac's defaults when it ran (the paper's: four critics, eq. 10, λ 0.1), pinned since they changed
  variance_sac:   {algorithm: variance_sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40,
                   algorithm.n_critics: 4, algorithm.target: eq10, algorithm.lam: 0.1}
  # no minimum over target critics: Scilab-RL's tuned SAC + HER configurations for FetchPush / PickAndPlace use
  # one critic, and on AntReach the minimum of four critics learned far later than that of two
  one-critic:     {algorithm: sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40, algorithm.n_critics: 1}
  # one critic with the TD target clipped to [-1/(1-γ), 0]: does the clip stop one-critic's divergence?
  one-critic-clip: {algorithm: sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40, algorithm.n_critics: 1, algorithm.clip_target: true}
  # one-critic-clip in fp32: does the gain the fp32 run showed on seed 1 carry over to the clipped one critic?
  one-critic-clip-fp32: {algorithm: sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40, algorithm.n_critics: 1, algorithm.clip_target: true, precision: fp32}
  # the defaults in fp32: is bf16 autocast (every other run here) costing the critic precision it needs?
  fp32:           {algorithm: sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40, precision: fp32}
  # variance_sac's defaults since session 10 (two critics, eq. 11, λ 0.2; fp32 in the curious_sac study: IQM 0.82 at
  # five seeds, 45-78 min to 0.8) under bf16 autocast, for the 30-minute target
  variance_sac-bf16: {algorithm: variance_sac, algorithm.her_priority: energy, algorithm.n_step: 1, n_epochs: 40,
                      algorithm.n_critics: 2, algorithm.target: eq11, algorithm.lam: 0.2}
