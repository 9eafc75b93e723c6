# BlockStack's other tasks of issue 13, trained with the best measured SAC configuration on the default task
# (screen study: one critic, TD target clipped to the return's range): pushing one block with no gripper goal
# (`env.gripper_goal=none`) and the two-block stack (the stretch target), 200,000 env steps each; and the push task
# with variance_sac's defaults, the configuration that learns the default task (push-variance_sac).
#   python experiments/run_study.py block_stack_tasks --tracking-uri <store>   # runs the seeds still missing
#   python experiments/report.py block_stack_tasks --tracking-uri none          # tables and curves from the exports
# push and two-blocks are different tasks, so the report's comparison between them is not a verdict on a
# setting; each row stands on its own against its task's floor (docs/tuning.md). push-variance_sac against push
# is one: the same task, SAC's best configuration against variance_sac's defaults.
name: block_stack_tasks
seeds: [1, 2, 3]
threshold: 0.8
common:
  precision: auto           # bf16 on the Xeon these runs used, as one-critic-clip in the screen
  eval_episodes: 20
  n_epochs: 40
  epoch_steps: 5000         # 200,000 env steps
  algorithm.gamma: 0.98
  algorithm.batch_size: 512
  algorithm.updates_per_step: 0.5
  algorithm.random_eps: 0.3
  algorithm.hidden: [256, 256, 256]
  algorithm.her_priority: energy
  algorithm.n_step: 1
  algorithm.n_critics: 1
  algorithm.clip_target: true
environments:
  BlockStack:
    seeds_per_configuration:
      two-blocks: [1]       # the stretch target: one seed is what the session's compute allowed
      push: [1, 2, 3, 4, 5]
      push-variance_sac: [1, 2, 3]  # issue 13's push target with the configuration that learns the default task
panels:
  "BlockStack's other tasks: SAC (one critic, clipped TD target) and variance SAC's defaults": [push, push-variance_sac, two-blocks]
reference: push
configurations:
  push:        {algorithm: sac, env.n_blocks: 1, env.gripper_goal: none}
  two-blocks:  {algorithm: sac, env.n_blocks: 2, env.gripper_goal: above}
  # variance_sac's defaults (two critics, eq. 11, λ 0.2, no clip, fp32: IQM 0.82 over five seeds on the default
  # task in the curious_sac study) on the push task
  push-variance_sac: {algorithm: variance_sac, env.n_blocks: 1, env.gripper_goal: none, algorithm.n_critics: 2,
                      algorithm.clip_target: false, algorithm.target: eq11, algorithm.lam: 0.2, precision: fp32}
