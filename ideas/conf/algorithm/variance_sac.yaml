# Variance-driven curious SAC (ideas/algorithms/variance_sac.py): SAC's settings plus the curiosity bonus.
defaults:
  - sac
  - _self_

name: variance_sac
n_critics: 4
lam: 0.1              # λ in [0, 1], weight of the normalised critic variance S
target: eq10          # eq10 | eq11
var_momentum: 0.99    # EMA momentum of the Var_min / Var_max estimates
