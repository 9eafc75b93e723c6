# @package _global_
# AntReach (ideas/envs/ant_reach.py): a four-legged ant brings its torso to a goal position.
# Choosing env=AntReach also brings its budget, evaluation and algorithm settings below (docs/tuning.md, "AntReach");
# the command line wins. They are framework-level keys, so every plugin inherits them.
env:
  name: AntReach
  goal_range: 6.5
  start_range: 6.0
  min_start_distance: 8.0
  distance_threshold: 0.4
  frame_skip: 40            # physics steps of timestep s per env step: a 0.4 s control period, as Scilab-RL's AntReacher
  timestep: 0.01
  integrator: RK4           # Euler with timestep=0.005 frame_skip=80 costs half as much (ideas/envs/ant_reach.py)
  motor_gear: 30.0          # torque of each leg motor at |action| = 1; at 150 random actions flip the ant in ~35 steps
  max_episode_steps: 500
n_epochs: 15
epoch_steps: 10000          # 150,000 env steps, evaluated every 10,000 (20 episodes of 500 steps cost ~30 s);
                            # three seeds run to 300,000 gained nothing after 150,000 (docs/tuning.md)
eval_episodes: 20
algorithm:
  gamma: 0.98               # a goal 8-17 m away is ~80-170 steps of walking: 0.95^80 = 0.017, 0.98^80 = 0.20
  batch_size: 512
  updates_per_step: 0.5     # 256 samples per env step, as BlockStack
hierarchy:                  # for hierarchy.levels=2 hierarchy.time_scales=[25]; a flat agent (the default) sets them aside
  subgoal_offset: [1.5, 1.5, 0.25]  # at levels >= 2: a subgoal within 1.5 m (x, y), 0.25 m (z) of the torso, what a
                                    # lower level learns to walk in 25 steps (docs/tuning.md, "Agents of two levels")
  hindsight_windows: 24    # the upper level also learns from every later start step of a subgoal: 476 transitions
                            # per episode instead of 20 (first test success at 40,000 env steps on seed 1, not 0.05)
  algorithm:
    level1:
      updates_per_step: 5   # per subgoal: 100 updates per episode for the upper level's 20 subgoals (0.5 gave 10)
