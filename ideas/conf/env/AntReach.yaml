# @package _global_
# AntReach (ideas/envs/ant_reach.py): a four-legged ant brings its torso to a goal position.
# Choosing env=AntReach also brings its budget and evaluation below (docs/tuning.md); the command line wins.
env:
  name: AntReach
  goal_range: 6.5
  start_range: 6.0
  min_start_distance: 8.0
  distance_threshold: 0.4
  frame_skip: 5             # physics steps of 0.01 s per env step (control period 0.05 s)
  motor_gear: 150.0         # torque of each leg motor at |action| = 1
  max_episode_steps: 500
n_epochs: 60
epoch_steps: 5000           # 300,000 env steps
eval_episodes: 20
