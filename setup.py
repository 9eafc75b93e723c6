"""Installation script for the ``ideas`` goal-conditioned RL framework."""

from setuptools import find_packages, setup

setup(
    name="ideas",
    version="0.1.0",
    description="Goal-conditioned deep RL in MuJoCo: SAC, HER, MPI workers, Hydra and MLflow.",
    packages=find_packages(include=["ideas", "ideas.*"]),
    package_data={"ideas": ["conf/*.yaml", "conf/*/*.yaml", "conf/hydra/*/*.yaml", "envs/assets/*.xml"]},
    entry_points={"console_scripts": ["ideas-train = ideas.train:main"]},
    python_requires=">=3.10",
    install_requires=[
        "torch>=2.2,<3",
        "gymnasium>=1.0,<2",
        "gymnasium-robotics>=1.3,<2",
        # Fetch envs of gymnasium-robotics 1.4.2 crash in set_joint_qpos on mujoco >= 3.12.
        "mujoco>=3.1,<3.12",
        "mlflow>=2.10,<4",
        "hydra-core>=1.3,<1.4",
        "omegaconf>=2.3,<2.4",
        "mpi4py>=4.0",
        "mpich>=4.1",
        "matplotlib>=3.7",
        "tqdm>=4.60",
        "numpy>=1.24",
    ],
    extras_require={
        "dev": ["pytest>=8", "pytest-xdist>=3.5", "ruff>=0.5", "scipy>=1.10", "optuna>=4"],
        "bench": ["stable-baselines3>=2.3", "sbx-rl>=0.20"],  # benchmarks/suite.py, benchmarks/peers.py
        # Hydra's submitit launcher: study seeds as SLURM jobs (hydra/launcher=submitit_slurm), or local processes.
        "cluster": ["hydra-submitit-launcher>=1.2"],
    },
)
