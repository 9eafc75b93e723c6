# @package _global_
# AntFourRooms (ideas/envs/ant_four_rooms.py): AntReach's ant walks its torso to a goal in another of four rooms.
# Choosing env=AntFourRooms also brings its budget, evaluation and algorithm settings below; the command line wins.
# They are framework-level keys, so every plugin inherits them.
env:
  name: AntFourRooms
  door_width: 2.0           # as HAC's Ant Four Rooms; the ant's feet span 1.1-1.6 m
  distance_threshold: 0.4
  frame_skip: 40            # physics steps of timestep s per env step: a 0.4 s control period, as AntReach
  timestep: 0.01
  integrator: RK4           # Euler with timestep=0.005 frame_skip=80 costs half as much (ideas/envs/ant_reach.py)
  motor_gear: 30.0          # torque of each leg motor at |action| = 1, as AntReach
  max_episode_steps: 500    # a scripted trot through the doorways first reaches the goal after 49-114 steps (10 seeds)
n_epochs: 25
epoch_steps: 20000          # 500,000 env steps (1,000 episodes), evaluated every 20,000 (20 episodes of 500 steps)
eval_episodes: 20
algorithm:
  gamma: 0.99               # the way through the doorways is 10 m on average, up to 18: ~100-180 steps of walking;
                            # 0.98^150 = 0.05, 0.99^150 = 0.22
  batch_size: 512
  updates_per_step: 0.5     # 256 samples per env step, as AntReach
hierarchy:                  # the task levels are for (HAC's Ant Four Rooms); hierarchy.levels=1 trains it flat
  levels: 2
  time_scales: [25]         # 20 subgoals of 25 steps; a scripted trot covers 2-3 m in 13-19 steps
  subgoal_offset: [1.5, 1.5, 0.25]                # AntReach's, for the same ant and time scale
  hindsight_windows: 24                           # AntReach's: every later start step of a subgoal
  algorithm: {level1: {updates_per_step: 5}}     # AntReach's: 100 upper-level updates per episode
