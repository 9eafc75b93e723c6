# Settings searched for training seconds to success: AntReach, flat sac, the new physics (Euler 0.005 s × 80).
# Declared before the first trial. Each trial is one ordinary training run (an MLflow run of experiment `name`)
# on a development seed; the settings chosen here are judged on fresh seeds 301-305, never on these.
name: search-ant-reach
threshold: 0.8               # objective: training seconds (evaluation excluded) to the first test success >= 0.8
seconds_cap: 900             # a trial not there after this much training is stopped (the target: 600); its objective is
                             # seconds_cap · (2 - best success), so it ranks behind every trial that got there
development_seeds: [201, 202, 203]   # trial i trains on seed development_seeds[i mod 3]
trials: 10
parallel: 2                  # trials at once, each pinned to its own core
fixed:                       # every trial's overrides besides the searched ones
  - algorithm=sac
  - env=AntReach
  - env.integrator=Euler     # the physics at half the cost (ideas/envs/ant_reach.py)
  - env.timestep=0.005
  - env.frame_skip=80
  - n_epochs=15              # at most 150,000 env steps, evaluated every 10,000 (20 test episodes)
  - epoch_steps=10000
  - early_stop.success_rate=0.8
  - early_stop.patience=1
space:                       # what the anchors vary (HAC: 3x64, batch 1024, ~0.06 updates per env step)
  algorithm.hidden: {choices: ["[64,64,64]", "[128,128,128]", "[256,256]", "[256,256,256]"]}
  algorithm.batch_size: {choices: [256, 512, 1024]}
  algorithm.updates_per_step: {low: 0.03, high: 0.5, log: true}
pruner:                      # Optuna's median rule on the best success so far at each minute of training
  startup_trials: 4
  warmup_minutes: 4
