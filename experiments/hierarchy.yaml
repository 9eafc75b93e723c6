# Agents of several levels (hierarchy.levels, HAC: ideas/hierarchy.py) against flat agents at the same budget.
#   python experiments/run_study.py hierarchy --env AntReach --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py hierarchy --tracking-uri none                         # tables and curves
# Declared before its first run; revised once, before any run of it was exported, after the development runs on
# AntReach seed 1 (docs/tuning.md, "Agents of two levels"): subgoals anywhere in the goal box (HAC's, this
# declaration's first `sac-levels2`) scored 0.00 at every evaluation of seed 1 to 80,000 env steps; the two-level
# configurations are now those development chose, the env configs' settings for their levels: subgoals within
# 1.5 m (x, y) and 0.25 m (z) of the torso (`hierarchy.subgoal_offset`), in a box of the heights of a standing
# ant, and 5 updates per subgoal for the upper level (100 per episode; 10 at the bottom's 0.5 per transition).
# Seed 1 is a development seed, so AntReach is judged on seeds 2-4.
# Revised a second time, after `sac-levels2`'s AntReach seed 2 had run (final test success 0.10, exported) and
# before any run of the configurations added: the development run G2 on seed 1 (docs/tuning.md) gave the upper
# level hindsight windows (`hierarchy.hindsight_windows: 24`, every later start step of a subgoal, 476 upper-level
# transitions per episode instead of 20) and reached test success 0.45 and 0.40 at 40,000 and 50,000 env steps,
# where every earlier two-level run stood at 0.00-0.05. The configurations with windows (`…-levels2w`) replace
# `sac-levels2` wherever it had not run: its AntReach seeds 3-4 are not run, and seed 2 stays reported beside them.
# The comparisons:
#   - AntReach (the default task and budget, 150,000 env steps): `sac-levels2w` (two levels, 25 env steps per
#     subgoal, 20 subgoals per episode, hindsight windows), seeds 2-4. Target: IQM of final test success >= 0.8,
#     so levels cost little where they are not needed. `sac-levels2` (no windows, HAC's one transition per
#     subgoal), seed 2 only, beside it without a comparison. The flat reference is the curious_sac study's `sac` on AntReach (five
#     seeds, IQM 0.87, the same settings as pinned here, in bf16 on the machine they ran on); those runs predate
#     the algorithm.clip_target key, so the study tool cannot reuse them here, and they are not rerun.
#   - AntFourRooms (500,000 env steps, the env's defaults: two levels of 25 steps per subgoal with hindsight
#     windows, γ 0.99): `sac-levels2w` against flat `sac-flat` on seeds 1-3 (target: levels=2 IQM >= 0.6; the
#     verdict is the IQM difference with its 95 % bootstrap interval and the exact Mann-Whitney test), and the
#     curious hierarchy: `variance_sac-levels2w` against `sac-levels2w` on seeds 1-5 each (sac-levels2w's seeds
#     1-3 count for both). No AntFourRooms run was made while the settings were developed.
# Revised a third time, before any AntFourRooms run of this study and before AntReach's seeds 5-6: AntFourRooms'
# settings are those its development seeds 901-902 chose (docs/tuning.md, "AntFourRooms at two levels"), pinned
# below in place of the env's defaults: 3x128 networks and batch 256 (the defaults' 3x256 and 512 cost 2.9 h per
# 500,000 env steps) and the Euler physics at half the simulator's cost (env.integrator=Euler env.timestep=0.005
# env.frame_skip=80: the same 0.4 s control period, the same scripted-trot and do-nothing rates, BENCHMARKS.md),
# about 1.5 h of training per run on one core of a 2-core AMD EPYC. Three levels join (`sac-levels3w`: 25 env steps per level-1 subgoal, 4
# level-1 subgoals per level-2 subgoal, 5 per episode; level 2's subgoal offsets 4x level 1's; 20 updates per
# level-2 subgoal, 100 per episode as level 1's; development seed 901), and every AntFourRooms configuration runs
# seeds 1-5: 20 runs, about 30 core-hours, continued where stopped. AntReach's two levels get seeds 5-6, for the
# five seeds (2-6) the four-rooms issue asks of them.
# Revised a fourth time, after its AntFourRooms two-level seed 1 had run (`sac-levels2w`: 0.42 of 50 test episodes,
# exported) and before any other two- or three-level AntFourRooms run finished: the development seeds 901-902
# (docs/tuning.md, "AntFourRooms at two levels") found that the lower level misses subgoals below the torso, and
# that subgoal heights within 0.05 m of the torso (`hierarchy.subgoal_offset: [1.5, 1.5, 0.05]`) lift its subgoal
# success and the agents' test success; the rule that adopts them was written before those runs ended. The
# AntFourRooms configurations with levels are now `sac-levels2z`, `sac-levels3z` and `variance_sac-levels2z`
# (the `…w` ones with the lower heights; three levels' level-2 heights are 4x, 0.2 m, held in the same box), seeds
# 1-5 each; `sac-levels2w` keeps its seed 1, reported beside them (its seed 2, stopped at 120,000 env steps, is not
# continued). The primary comparison is `sac-levels2z` against `sac-flat` (target: IQM >= 0.6); the secondary ones
# are three levels against flat and against two, and variance_sac against sac at two levels. AntReach keeps its
# settings (±0.25 m).
# Seeds of different configurations are not paired.
name: hierarchy
seeds: [1, 2, 3]
threshold: 0.8
environments:
  AntReach:                 # curious_sac's AntReach settings
    seeds: [2, 3, 4, 5, 6]  # seed 1 developed the hierarchy's settings; 5-6 added by the third revision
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
    configurations: [sac-levels2, sac-levels2w]
    seeds_per_configuration:
      sac-levels2: [2]      # replaced by sac-levels2w after seed 2 (see the top)
  AntFourRooms:             # the env's defaults (ideas/conf/env/AntFourRooms.yaml) but for the physics, width, batch
    seeds: [1, 2, 3, 4, 5]
    env.door_width: 2.0
    env.distance_threshold: 0.4
    env.integrator: Euler
    env.timestep: 0.005
    env.frame_skip: 80
    env.motor_gear: 30.0
    env.max_episode_steps: 500
    n_epochs: 25
    epoch_steps: 20000      # 500,000 env steps
    eval_episodes: 20
    algorithm.gamma: 0.99
    algorithm.hidden: [128, 128, 128]
    algorithm.batch_size: 256
    algorithm.updates_per_step: 0.5
    configurations: [sac-flat, sac-levels2z, sac-levels3z, variance_sac-levels2z, sac-levels2w]
    seeds_per_configuration:
      sac-levels2w: [1]     # the third revision's heights (see the top)
comparisons:
  primary: {configuration: sac-levels2z, reference: sac-flat}
  secondary:
    - {configuration: sac-levels3z, reference: sac-flat}
    - {configuration: sac-levels3z, reference: sac-levels2z}
    - {configuration: variance_sac-levels2z, reference: sac-levels2z}
configurations:             # the levels' settings AntReach's and AntFourRooms' configs bring, pinned
  sac-levels2:
    {algorithm: sac, hierarchy.levels: 2, hierarchy.time_scales: [25], hierarchy.subgoal_offset: [1.5, 1.5, 0.25],
     hierarchy.hindsight_windows: 0, hierarchy.algorithm.level1.updates_per_step: 5}
  sac-levels2w:
    {algorithm: sac, hierarchy.levels: 2, hierarchy.time_scales: [25], hierarchy.subgoal_offset: [1.5, 1.5, 0.25],
     hierarchy.hindsight_windows: 24, hierarchy.algorithm.level1.updates_per_step: 5}
  sac-flat:     {algorithm: sac, hierarchy.levels: 1}
  sac-levels2z:
    {algorithm: sac, hierarchy.levels: 2, hierarchy.time_scales: [25], hierarchy.subgoal_offset: [1.5, 1.5, 0.05],
     hierarchy.hindsight_windows: 24, hierarchy.algorithm.level1.updates_per_step: 5}
  sac-levels3z:
    {algorithm: sac, hierarchy.levels: 3, hierarchy.time_scales: [25, 4], hierarchy.subgoal_offset: [1.5, 1.5, 0.05],
     hierarchy.hindsight_windows: 24, hierarchy.algorithm.level1.updates_per_step: 5,
     +hierarchy.algorithm.level2.updates_per_step: 20}
  variance_sac-levels2z:
    {algorithm: variance_sac, hierarchy.levels: 2, hierarchy.time_scales: [25],
     hierarchy.subgoal_offset: [1.5, 1.5, 0.05], hierarchy.hindsight_windows: 24,
     hierarchy.algorithm.level1.updates_per_step: 5}
