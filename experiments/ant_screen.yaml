# The screen behind AntReach's per-environment defaults (docs/tuning.md, "AntReach"): the default task (start
# and goal > 8 m apart in a 15 m arena, 0.4 m threshold, 500-step episodes) with the control period of
# Scilab-RL's AntReacher (0.4 s per env step: env.frame_skip=40 physics steps of 0.01 s) instead of 0.05 s,
# with the motors' gear at 150 (the MJCF's, Gymnasium's Ant) or 30 (random actions no longer flip the ant).
#   python experiments/run_study.py ant_screen --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py ant_screen --tracking-uri none          # tables and curves from the exports
name: ant_screen
seeds: [1, 2, 3]
threshold: 0.8
common:
  env.goal_range: 6.5
  env.start_range: 6.0
  env.min_start_distance: 8.0
  env.distance_threshold: 0.4
  env.max_episode_steps: 500
  n_epochs: 60
  epoch_steps: 5000         # 300,000 env steps
  eval_episodes: 10
  algorithm.gamma: 0.98
  algorithm.batch_size: 512
  algorithm.updates_per_step: 0.5
  algorithm.random_eps: 0.0
  algorithm.her_priority: uniform
  algorithm.n_step: 1
environments:
  AntReach: {}
panels:
  "SAC on AntReach (default task), control period 0.4 s": [period-0.4s, period-0.4s-gear30]
configurations:
  period-0.4s:          {algorithm: sac, env.frame_skip: 40, env.motor_gear: 150.0}
  period-0.4s-gear30:   {algorithm: sac, env.frame_skip: 40, env.motor_gear: 30.0}
