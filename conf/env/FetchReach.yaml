# gymnasium-robotics FetchReach-v4: move the gripper to a goal position.
name: FetchReach
max_episode_steps: 50
