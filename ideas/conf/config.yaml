# Defaults of every run; override any key on the command line, e.g. `seed=3 algorithm.gamma=0.98`.
# Order: these run defaults first, then the algorithm's (its declared defaults, ideas/algorithm_configs.py), then the
# env's file (which may set the budget, evaluation and framework-level algorithm settings its task needs), then the
# command line, which always wins.
defaults:
  - _self_
  - algorithm: sac
  - env: FetchReach
  - override hydra/job_logging: ideas   # log lines to <run dir>/train.log, warnings on the console

seed: 1
n_epochs: 10
epoch_steps: 1000        # env steps per epoch per worker
eval_episodes: 10        # deterministic test episodes per epoch per worker
torch_threads: 1
device: cpu
precision: auto         # auto | fp32 | bf16 (autocast for the updates)
video: false             # true: a GIF of a test episode as an artifact (needs libegl1)
mlflow:
  tracking_uri: sqlite:///mlflow.db
  experiment: ideas
checkpoint:
  buffer: true           # include the replay buffer in checkpoint.pt (exact resume)
resume: null             # a run directory or MLflow run id to continue
hierarchy:                 # HAC levels (ideas/hierarchy.py); an env's config may bring them (env=AntFourRooms)
  levels: 1                # 1: a flat agent
  time_scales: []          # actions of the level below per subgoal, one per level above the bottom, bottom-up: [25]
  subgoal_test_rate: 0.3   # levels below try a subgoal without exploration noise; a miss costs the proposer -H (H: its subgoals per attempt)
  subgoal_noise: 0.1       # std of the Gaussian noise on training subgoals (policy units, [-1, 1])
  subgoal_offset: []       # per goal coordinate, how far from the achieved goal a level-1 subgoal may be (higher levels: scaled by their env steps per subgoal); []: anywhere
  hindsight_windows: 0     # an upper level also learns from its attempts cut at that many later steps; 0: HAC's
  algorithm: {}            # per-level algorithm keys: +hierarchy.algorithm.level1.lam=0.1 (level0 = bottom)
early_stop:
  success_rate: null     # e.g. 0.95 to stop once reached
  patience: 1
hydra:
  run:                     # to the microsecond: runs started together get their own directories
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
