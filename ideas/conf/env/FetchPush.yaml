# @package _global_
# gymnasium-robotics FetchPush-v4: push a block to a goal on the table (the reference for BlockStack's pushing).
# Brings BlockStack's run settings (see ideas/conf/env/BlockStack.yaml and docs/tuning.md).
env:
  name: FetchPush
  max_episode_steps: 50
n_epochs: 40
epoch_steps: 5000
eval_episodes: 20
algorithm:
  gamma: 0.98
  batch_size: 512
  updates_per_step: 0.5
  random_eps: 0.3
  her_priority: energy
