# Agents of several levels (hierarchy.levels, HAC: ideas/hierarchy.py) against flat agents at the same budget.
#   python experiments/run_study.py hierarchy --env AntReach --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py hierarchy --tracking-uri none                         # tables and curves
# Declared before its first run. The comparisons:
#   - AntReach (the default task and budget, 150,000 env steps): `sac-levels2` (two levels, 25 env steps per
#     subgoal, 20 subgoals per episode), seeds 1-3. Target: IQM of final test success >= 0.8, so levels cost
#     little where they are not needed. The flat reference is the curious_sac study's `sac` on AntReach (five
#     seeds, IQM 0.87, the same settings as pinned here, in bf16 on the machine they ran on); those runs predate
#     the algorithm.clip_target key, so the study tool cannot reuse them here, and they are not rerun.
#   - AntFourRooms (500,000 env steps, the env's defaults: two levels of 25 steps per subgoal, γ 0.99):
#     `sac-levels2` against flat `sac-flat` on seeds 1-3 (target: levels=2 IQM >= 0.6; the verdict is the IQM
#     difference with its 95 % bootstrap interval and the exact Mann-Whitney test), and the curious hierarchy:
#     `variance_sac-levels2` against `sac-levels2` on seeds 1-5 each (sac-levels2's seeds 1-3 count for both).
# Seeds of different configurations are not paired.
# Revision pending, before any run of this study is exported: `sac-levels2` (subgoals anywhere in the goal box)
# scored 0.00 at every evaluation of AntReach seed 1 to 80,000 env steps (killed there, not exported), and the
# hierarchy's settings (relative subgoals, `hierarchy.subgoal_offset`; the upper level's update rate) are being
# developed on AntReach seed 1 (docs/tuning.md, "Agents of two levels"). The configurations will be revised
# here, committed before their runs, and judged on seeds they were not developed on (AntReach seeds 2-4).
name: hierarchy
seeds: [1, 2, 3]
threshold: 0.8
environments:
  AntReach:                 # curious_sac's AntReach settings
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
    configurations: [sac-levels2]
  AntFourRooms:             # the env's defaults (ideas/conf/env/AntFourRooms.yaml), pinned
    env.door_width: 2.0
    env.distance_threshold: 0.4
    env.frame_skip: 40
    env.motor_gear: 30.0
    env.max_episode_steps: 500
    n_epochs: 25
    epoch_steps: 20000      # 500,000 env steps
    eval_episodes: 20
    algorithm.gamma: 0.99
    algorithm.batch_size: 512
    algorithm.updates_per_step: 0.5
    configurations: [sac-flat, sac-levels2, variance_sac-levels2]
    seeds_per_configuration:
      sac-levels2: [1, 2, 3, 4, 5]
      variance_sac-levels2: [1, 2, 3, 4, 5]
comparisons:
  primary: {configuration: sac-levels2, reference: sac-flat}
  secondary:
    - {configuration: variance_sac-levels2, reference: sac-levels2}
configurations:
  sac-levels2:  {algorithm: sac, hierarchy.levels: 2, hierarchy.time_scales: [25]}
  sac-flat:     {algorithm: sac, hierarchy.levels: 1}
  variance_sac-levels2: {algorithm: variance_sac, hierarchy.levels: 2, hierarchy.time_scales: [25]}
