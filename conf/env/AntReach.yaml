# AntReach (ideas/envs/ant_reach.py): a four-legged ant brings its torso to a goal position.
name: AntReach
goal_range: 6.5
start_range: 6.0
min_start_distance: 8.0
distance_threshold: 0.4
max_episode_steps: 500
