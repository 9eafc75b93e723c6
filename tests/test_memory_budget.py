"""The memory a run needs is estimated from its config and refused in one line when the machine lacks it."""

import dataclasses
import re

import numpy as np
import pytest

from ideas import memory_budget
from ideas.actor_critic import ActorCriticNetworks
from ideas.algorithms.sac import SAC
from ideas.envs.registry import ENVS, SpaceSizes, make_env
from ideas.her import HerReplayBuffer
from ideas.hyperparameters import ConfigError
from ideas.memory_budget import estimate, memory_problem, replay_bytes
from ideas.runner import trainer_for
from tests.conftest import compose_spec, make_level, run_train

GIB = 2**30
HUGE_BUFFER = "algorithm.buffer_size=1000000000000"  # issue 36, item 13: a 37 TiB allocation traceback before
HUGE_LAYER = "algorithm.hidden=[10000000000]"


@pytest.fixture
def machine(monkeypatch):
    """A machine with 16 GiB available and no MPI launcher around."""
    monkeypatch.setattr(memory_budget, "available_memory", lambda: 16 * GIB)
    for name in memory_budget.LOCAL_WORKER_VARS:
        monkeypatch.delenv(name, raising=False)


@pytest.mark.parametrize(
    ("name", "overrides"), [*((name, {}) for name in ENVS), ("BlockStack", {"n_blocks": 3, "gripper_goal": "none"})]
)
def test_declared_space_sizes_are_the_built_envs(name, overrides):
    params = ENVS[name].Parameters(**overrides)
    env = make_env(name, params)
    spaces = env.observation_space
    built = (spaces["observation"].shape[0], spaces["desired_goal"].shape[0], env.action_space.shape[0])
    assert ENVS[name].sizes(params) == built


def test_replay_estimate_is_what_the_buffer_allocates():
    sizes = SpaceSizes(42, 9, 4)
    buffer = HerReplayBuffer(1_030, 100, *sizes, her_k=4, reward_fn=None, rng=np.random.default_rng(0))
    assert replay_bytes(1_030, 100, sizes) == buffer.nbytes + buffer.energy.nbytes + buffer.lengths.nbytes


def test_the_plugin_counts_what_its_declared_networks_hold():
    """Every parameter once, each trained one three more times (gradient, Adam's two moments), target copies
    once, plus one batch's output of every trained layer; a plugin that declares fewer networks counts fewer."""
    level = make_level("algorithm.hidden=[32,16]", "algorithm.n_critics=3")
    trained = [p for opt in level.optimizers().values() for group in opt.param_groups for p in group["params"]]
    stored = sum(p.numel() for module in level.modules().values() for p in module.parameters())
    floats = stored + 3 * sum(p.numel() for p in trained)
    sizes = (level.input_dim, level.act_dim, level.hp)
    assert SAC.training_floats(*sizes, batch_size=0) == floats
    outputs = 32 + 16 + 2 * level.act_dim + 3 * (32 + 16 + 1)  # the actor's layers, then the 3 critics'
    assert SAC.training_floats(*sizes, batch_size=10) == floats + 10 * outputs
    no_targets = type("NoTargets", (SAC,), {"Networks": ActorCriticNetworks(target_critics=False, temperature=True)})
    critics = sum(p.numel() for p in level.critics.parameters())
    assert floats - no_targets.training_floats(*sizes, batch_size=0) == critics


@pytest.mark.parametrize("env", ["FetchReach", "BlockStack", "AntReach"])
def test_every_default_run_needs_well_under_a_gibibyte(env):
    spec = compose_spec(f"env={env}")
    need = estimate(spec.algorithm, spec.level_hps, ENVS[env], spec.env_params)
    assert 10 * 2**20 < need.total < GIB


def test_a_buffer_beyond_the_memory_is_refused_with_the_size_that_fits(machine):
    with pytest.raises(ConfigError) as refused:
        compose_spec(HUGE_BUFFER)
    message = str(refused.value)
    head = "algorithm.buffer_size=1000000000000 needs at least 74 TiB of memory (replay buffer 74 TiB, networks "
    assert message.startswith(head) and "but this machine has 16 GiB available; lower it to " in message, message
    fits = int(message.rsplit("lower it to ", 1)[1].split()[0])
    compose_spec(f"algorithm.buffer_size={fits}")
    with pytest.raises(ConfigError, match="needs at least"):
        compose_spec(f"algorithm.buffer_size={fits + 50}")  # one more 50-step episode


def test_networks_beyond_the_memory_are_refused_naming_the_layers(machine):
    with pytest.raises(ConfigError, match=r"^algorithm\.hidden=\[10000000000\] needs at least .* TiB .* narrower"):
        compose_spec(HUGE_LAYER)


def test_every_worker_on_the_machine_needs_its_own_buffer(machine, monkeypatch):
    buffer = "algorithm.buffer_size=100000000"  # 7.6 GiB with FetchReach
    compose_spec(buffer)
    monkeypatch.setenv("OMPI_COMM_WORLD_LOCAL_SIZE", "4")
    with pytest.raises(ConfigError, match=r"needs at least 30\.\d GiB .* for each of 4 workers on this machine"):
        compose_spec(buffer)


def test_with_cuda_the_networks_count_against_the_gpu(machine, monkeypatch):
    monkeypatch.setattr(memory_budget, "gpu_memory", lambda: GIB)
    spec = compose_spec("algorithm.hidden=[10000,10000]")  # 5.3 GiB of networks: fit the host, not a 1 GiB GPU
    on_gpu = dataclasses.replace(spec, run=dataclasses.replace(spec.run, device="cuda"))
    problem = memory_problem(on_gpu)
    assert re.match(r"algorithm\.hidden=\[10000, 10000\] needs at least .*, but the GPU has 1", problem), problem


def test_available_memory_is_meminfo_capped_by_the_cgroup_limit(tmp_path, monkeypatch):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:       24000000 kB\nMemAvailable:    2000000 kB\n")
    monkeypatch.setattr(memory_budget, "MEMINFO", meminfo)
    monkeypatch.setattr(memory_budget, "CGROUP", tmp_path)
    assert memory_budget.available_memory() == 2_000_000 * 1024
    (tmp_path / "memory.max").write_text("1000000000\n")
    (tmp_path / "memory.current").write_text("400000000\n")
    assert memory_budget.available_memory() == 600_000_000
    (tmp_path / "memory.max").write_text("max\n")
    assert memory_budget.available_memory() == 2_000_000 * 1024


def test_the_command_line_refuses_in_one_line_and_leaves_nothing(tmp_path):
    result = run_train(tmp_path, HUGE_BUFFER, seeded=False)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and errors[0].startswith("error: algorithm.buffer_size=1000000000000 needs"), result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "mlflow.db").exists()


def test_a_hierarchys_estimate_is_what_every_level_allocates():
    levels = ("hierarchy.levels=2", "hierarchy.time_scales=[10]", "algorithm.buffer_size=1000", "algorithm.hidden=[8]")
    spec = compose_spec(*levels)
    trainer = trainer_for(spec)
    allocated = 0
    for level in trainer.agent.levels:
        replay = level.replay
        allocated += replay.buffer.nbytes + replay.buffer.energy.nbytes + replay.buffer.lengths.nbytes
        if replay.penalties is not None:
            allocated += sum(a.nbytes for a in (replay.penalties.observations, replay.penalties.goals,
                                                replay.penalties.actions))
    need = estimate(spec.algorithm, spec.level_hps, ENVS[spec.env_name], spec.env_params, spec.hierarchy.horizons(50))
    assert need.replay == allocated
    flat = estimate(spec.algorithm, spec.level_hps[:1], ENVS[spec.env_name], spec.env_params)
    assert need.networks > flat.networks and need.replay > 1.5 * flat.replay  # the upper level is counted too


def test_a_hierarchys_buffer_beyond_the_memory_is_refused_with_a_size_that_fits(machine):
    levels = ("hierarchy.levels=2", "hierarchy.time_scales=[10]")
    with pytest.raises(ConfigError) as refused:
        compose_spec(HUGE_BUFFER, *levels)
    fits = int(str(refused.value).rsplit("lower it to ", 1)[1].split()[0])
    compose_spec(f"algorithm.buffer_size={fits}", *levels)
    with pytest.raises(ConfigError, match="needs at least"):
        compose_spec(f"algorithm.buffer_size={fits + 1000}", *levels)
