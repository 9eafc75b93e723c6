# Variance-driven curious SAC (ideas/algorithms/variance_sac.py): SAC's settings plus the curiosity bonus.
defaults:
  - sac
  - _self_

name: variance_sac
n_critics: 2          # the paper's is 4; the minimum of four target critics learns BlockStack and AntReach too late
lam: 0.2              # λ in [0, 1], weight of the normalised critic variance S (the paper's screen: 0.05-0.5)
target: eq11          # eq10 | eq11; eq11 with λ 0.2 and two critics: BlockStack IQM 0.82 over 5 seeds (docs/tuning.md)
var_momentum: 0.99    # EMA momentum of the Var_min / Var_max estimates
bonus: true           # false: the ablation, the TD target reweighted by λ (eq. 10/11) without λ·S
