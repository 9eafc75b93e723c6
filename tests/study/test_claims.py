"""Claims on a study's seeds: one launcher wins a seed, a dead launcher's claims expire, and two launchers started
together on one store train every declared run once."""

import os
import socket
import subprocess
import sys
import time

import yaml
from mlflow.tracking import MlflowClient

from ideas.study.claims import Claims, claims_folder
from tests.conftest import ROOT
from tests.study.test_study_end_to_end import TINY_STUDY


def test_of_two_launchers_claiming_the_same_seeds_each_seed_goes_to_one(tmp_path):
    first, second = Claims(tmp_path), Claims(tmp_path)
    second.owner = f"{socket.gethostname()}-{os.getppid()}"  # another live process of this host
    assert first.acquire("s", "FetchReach", "sac", [1, 2]) == ([1, 2], [])
    won, refused = second.acquire("s", "FetchReach", "sac", [2, 3])
    assert won == [3] and refused == [f"FetchReach-sac seed 2 is claimed by launcher {first.owner}; left to it"]
    first.release("s", "FetchReach", "sac", [2])
    assert second.acquire("s", "FetchReach", "sac", [2]) == ([2], [])
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == [f"FetchReach-sac-seed{s}.claim" for s in (1, 2, 3)]


def test_a_claim_of_a_dead_launcher_of_this_host_expires_at_once(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    path = Claims(tmp_path).path("s", "FetchReach", "sac", 1)
    path.parent.mkdir(parents=True)
    path.write_text(f"{socket.gethostname()}-{dead.stdout.strip()}\n")
    assert Claims(tmp_path).acquire("s", "FetchReach", "sac", [1]) == ([1], [])


def test_another_hosts_claim_expires_once_it_is_not_refreshed_for_the_ttl(tmp_path):
    path = Claims(tmp_path).path("s", "FetchReach", "sac", 1)
    path.parent.mkdir(parents=True)
    path.write_text("elsewhere-123\n")
    assert Claims(tmp_path, ttl=60).acquire("s", "FetchReach", "sac", [1])[0] == []
    stale = time.time() - 120
    os.utime(path, (stale, stale))
    assert Claims(tmp_path, ttl=60).acquire("s", "FetchReach", "sac", [1])[0] == [1]


def test_claims_lie_beside_a_sqlite_store_and_elsewhere_under_the_logs(tmp_path):
    assert claims_folder(f"sqlite:///{tmp_path / 'm.db'}", tmp_path / "logs") == tmp_path / "m.db.claims"
    assert claims_folder("http://tracking:5000", tmp_path / "logs") == tmp_path / "logs" / "claims"


def test_two_launchers_started_together_on_one_store_train_each_declared_run_once(tmp_path):
    declaration = dict(
        TINY_STUDY, name="together", seeds=[1, 2], environments={"FetchReach": {"n_epochs": 1, "epoch_steps": 50}}
    )
    study = tmp_path / "together.yaml"
    study.write_text(yaml.safe_dump(declaration))
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    command = [
        sys.executable,
        str(ROOT / "experiments" / "run_study.py"),
        str(study),
        "--tracking-uri",
        uri,
        "--exports",
        str(tmp_path / "runs"),
        "--logs",
        str(tmp_path / "logs"),
        "--split-seeds",
        "--parallel",
        "2",
    ]
    launchers = [
        subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for _ in range(2)
    ]
    outputs = [p.communicate(timeout=600)[0] for p in launchers]
    assert all(p.returncode == 0 for p in launchers), outputs
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("together").experiment_id])
    trained = sorted((r.data.params["algorithm.name"], r.data.params["seed"]) for r in runs)
    assert trained == [("sac", "1"), ("sac", "2"), ("variance_sac", "1"), ("variance_sac", "2")], outputs
    assert len(list((tmp_path / "runs").glob("*.json"))) == 4
    logs = sorted(p.name for p in (tmp_path / "logs").iterdir() if p.suffix == ".log")
    assert len(logs) == 4 and len({name.split(".", 1)[1] for name in logs}) <= 2  # each job's log names its launcher
    assert not list((tmp_path / "m.db.claims").rglob("*.claim"))  # every claim released
