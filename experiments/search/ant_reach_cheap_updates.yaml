# The second AntReach search, declared before its first trial, after the first (ant_reach.yaml) found nothing
# at 0.8 within 900 s. What changed and why (docs/tuning.md, "Time to success"):
# - updates per env step up to 1.0: below 0.15 the ant learned too little per env step;
# - the budget is training time, not env steps: up to 300,000 env steps, so a cheap trial is never stopped by
#   its step count before the cap;
# - n-step returns (3), which carry a reward back faster per update;
# - the widths measured cheapest per update on this CPU (3x64 at batch 256: 7 ms, 3x128: 8.5 ms, 3x256 at
#   batch 512: 23-44 ms; benchmarks/update_speed.py's bare-PyTorch floor is ~5 ms per update at 3x64).
# Development seeds 201-203; the setting chosen here is judged on fresh seeds 401-405, never on these.
name: search-ant-reach-cheap-updates
threshold: 0.8
seconds_cap: 900
development_seeds: [201, 202, 203]
trials: 12
parallel: 2
fixed:
  - algorithm=sac
  - env=AntReach
  - env.integrator=Euler
  - env.timestep=0.005
  - env.frame_skip=80
  - n_epochs=30              # at most 300,000 env steps, evaluated every 10,000 (20 test episodes)
  - epoch_steps=10000
  - early_stop.success_rate=0.8
  - early_stop.patience=1
space:
  algorithm.hidden: {choices: ["[64,64,64]", "[128,128,128]", "[256,256]"]}
  algorithm.batch_size: {choices: [256, 512, 1024]}
  algorithm.updates_per_step: {low: 0.1, high: 1.0, log: true}
  algorithm.n_step: {choices: [1, 3]}
pruner:
  startup_trials: 4
  warmup_minutes: 5
