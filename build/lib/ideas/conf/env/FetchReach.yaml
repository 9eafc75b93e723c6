# @package _global_
# gymnasium-robotics FetchReach-v4: move the gripper to a goal position. The run defaults of config.yaml
# (10 epochs × 1,000 env steps, 10 test episodes) and the algorithm's own settings learn it.
env:
  name: FetchReach
  max_episode_steps: 50
