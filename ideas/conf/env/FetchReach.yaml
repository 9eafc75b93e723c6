# @package _global_
# gymnasium-robotics FetchReach-v4: move the gripper to a goal position. The run defaults of config.yaml
# (10 epochs × 1,000 env steps, 10 test episodes) and the algorithm's own settings learn it, on narrower layers.
env:
  name: FetchReach
  max_episode_steps: 50
algorithm:
  hidden: [64, 64, 64]      # 0.9 test success in IQM 8.6 s of training against 17.5 s with 3×256, five fresh seeds
                            # (docs/tuning.md, "Time to success on FetchReach"); algorithm.hidden=[256,256,256]: before
