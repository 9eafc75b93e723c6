# @package _global_
# BlockStack (ideas/envs/block_stack.py): the Fetch arm stacks n blocks, the gripper ending above the tower.
# Choosing env=BlockStack also brings the run settings below; the command line still wins. They are run keys
# and the framework-level algorithm keys every plugin declares (ideas/framework.py), so a new plugin inherits
# them. How they were chosen and what they reach: docs/tuning.md.
env:
  name: BlockStack
  n_blocks: 1
  gripper_goal: above       # above | none
  gripper_height: 0.1
  distance_threshold: 0.05
  max_episode_steps: null   # null: max(50, 50·n_blocks)
n_epochs: 40
epoch_steps: 5000           # 200,000 env steps
eval_episodes: 20
precision: fp32             # seeds 1-3 each ended higher than under bf16 autocast (docs/tuning.md, "Precision")
algorithm:
  gamma: 0.98               # a 50-step task: 0.95^50 = 0.08 would hide the reward of a late success
  batch_size: 512
  updates_per_step: 0.5     # 256 samples per env step; ~66 env steps/s in fp32 beside a 2nd run (bf16 ~93)
  random_eps: 0.3           # uniformly random rollout actions, as baselines' HER explores
  her_priority: energy      # replay the episodes in which the block moved more often (docs/tuning.md, run E)
