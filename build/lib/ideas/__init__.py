"""ideas: goal-conditioned deep RL in MuJoCo (SAC, HER, MPI workers, Hydra config, MLflow tracking)."""
