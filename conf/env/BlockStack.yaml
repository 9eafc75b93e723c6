# BlockStack (ideas/envs/block_stack.py): the Fetch arm stacks n blocks, the gripper ending above the tower.
name: BlockStack
n_blocks: 1
gripper_goal: above       # above | none
gripper_height: 0.1
distance_threshold: 0.05
max_episode_steps: null   # null: max(50, 50·n_blocks)
