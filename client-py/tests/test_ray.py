"""gridsim-train --ray on a local Ray cluster (2 CPUs), against the real gridsim-server binary:
each of the 2 workers starts its own server; a short run writes gridsim-train's outputs, and a run
in which one worker's process is killed mid-run still finishes, with Ray's restart reported.

Ray is the `ray` extra (scripts/install.sh installs it). Without it these tests are skipped with
that reason, except under CI=true, where they fail.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys

import pytest

from gridsim_client.agents.ddpg import load_actor
from gridsim_client.cli import train_main
from gridsim_client.train import build_parser

try:
    import ray
except ImportError:  # pragma: no cover
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        raise
    pytest.skip("Ray is not installed (pip install 'gridsim-client[ray]'); under CI=true this fails", allow_module_level=True)

FILES = ("actor.pt", "checkpoint.pt", "returns.csv", "reward.png", "train_summary.json")


@pytest.fixture(scope="module")
def local_ray(server_bin):
    """A local Ray with 2 CPUs; its workers find the server binary under test."""
    # On a busy 2-core machine Ray's agents take longer to start than the raylet waits for them
    # by default (15 s: the raylet then aborts); give them 2 minutes.
    for k, v in (("RAY_agent_register_timeout_ms", "120000"), ("RAY_raylet_start_wait_time_s", "120")):
        os.environ.setdefault(k, v)
    for attempt in range(3):  # Ray gives its node 30 s to register: too little when the machine is swamped
        try:
            ray.init(num_cpus=2, include_dashboard=False, logging_level="warning", runtime_env={"env_vars": {"GRIDSIM_SERVER_BIN": str(server_bin)}})
            break
        except Exception as e:  # noqa: BLE001  (Ray raises a bare Exception here)
            if "timed out during startup" not in str(e) or attempt == 2:
                raise
            ray.shutdown()
    try:
        yield
    finally:
        ray.shutdown()


def _rows(out):
    with open(out / "returns.csv") as f:
        return list(csv.DictReader(f))


def _server_pids(binary) -> set[int]:
    r = subprocess.run(["pgrep", "-f", "-x", f"{binary} --listen 127.0.0.1:0.*"], capture_output=True, text=True)
    return {int(p) for p in r.stdout.split()}


def test_ray_run_with_two_workers(local_ray, server_bin, tmp_path):
    out = tmp_path / "ray"
    before = _server_pids(server_bin)
    code = train_main(["--ray", "--workers", "2", "--num-envs", "2", "--case", "ieee9", "--episodes", "6", "--seed", "3", "--out", str(out), "--no-progress"])
    assert code == 0
    for f in FILES:
        assert (out / f).is_file(), f
    rows = _rows(out)
    assert [int(r["episode"]) for r in rows] == list(range(1, 7))
    # 50 steps, or fewer when the simulation diverged (an episode of heavy exploration noise may).
    assert all(int(r["length"]) == 50 or (0 < int(r["length"]) < 50 and r["terminated"] == "1") for r in rows)
    # Six distinct episodes (distinct server seeds); episode j's noise is 1.6 * 0.99^j, as in a plain run.
    assert len({r["server_seed"] for r in rows}) == 6
    assert sorted(float(r["noise"]) for r in rows) == pytest.approx(sorted(1.6 * 0.99**j for j in range(6)))
    s = json.loads((out / "train_summary.json").read_text())
    assert s["episodes"] == 6 and s["steps_this_run"] == sum(int(r["length"]) for r in rows) > 250
    assert s["worker_restarts"] == [] and s["workers_lost"] == []
    assert s["ray"]["workers"] == 2 and s["ray"]["num_envs"] == 2 and s["ray"]["own_servers"] is True
    started = s["ray"]["workers_at_start"]
    assert len({w["pid"] for w in started}) == 2 and len({w["target"] for w in started}) == 2  # two servers
    assert s["time_s"]["simulation"] > 0 and s["time_s"]["of_which_learner_updates"] > 0
    actor, meta = load_actor(out / "actor.pt")
    assert meta["case"] == "ieee9" and meta["monitored_buses"] == [5, 6, 8] and meta["episodes"] == 6
    # The learner learnt: its actor is no longer the initial one (same seed, same initialisation).
    from gridsim_client.agents.ddpg import DDPG, Args, seed_everything

    seed_everything(3)
    fresh = DDPG(3, 2, Args(seed=3)).actor
    assert any(not bool((p1 == p2).all()) for p1, p2 in zip(actor.state_dict().values(), fresh.state_dict().values()))
    # The workers stopped their servers.
    assert _server_pids(server_bin) <= before


def test_ray_run_survives_a_killed_worker(local_ray, server_bin, tmp_path):
    out = tmp_path / "killed"
    before = _server_pids(server_bin)
    killed: list[int] = []

    def kill_worker_1(r):
        # After worker 1's first collection (it has been handed its next one): kill its process.
        if r["worker"] == 1 and not killed:
            killed.append(r["pid"])
            os.kill(r["pid"], signal.SIGKILL)

    from gridsim_client.ray_train import run_on_ray

    a = build_parser().parse_args(["--ray", "--workers", "2", "--num-envs", "1", "--episodes", "8", "--seed", "4", "--out", str(out), "--no-progress", "--max-restarts", "2"])
    logs: list[str] = []
    summary = run_on_ray(a, log=logs.append, on_result=kill_worker_1)
    assert killed, "worker 1 never reported"
    for f in FILES:
        assert (out / f).is_file(), f
    rows = _rows(out)
    assert len(rows) == 8 and all(int(r["length"]) == 50 or r["terminated"] == "1" for r in rows)
    assert len({r["server_seed"] for r in rows}) == 8  # no episode lost or played twice
    s = json.loads((out / "train_summary.json").read_text())
    assert s == json.loads(json.dumps(summary))
    [restart] = s["worker_restarts"]
    assert restart["worker"] == 1 and restart["old_pid"] == killed[0] and restart["new_pid"] != killed[0]
    assert s["workers_lost"] == []
    assert any("worker 1 died" in m and "restarted by Ray" in m for m in logs), logs
    # The killed worker's server went with it (die_with_parent), the others were stopped.
    assert _server_pids(server_bin) <= before


def test_plain_paths_do_not_import_ray():
    # Ray is imported by --ray runs only: the package, gridsim-train's parser and ray_train itself
    # load without it.
    code = "import sys, gridsim_client, gridsim_client.train as t, gridsim_client.ray_train; t.build_parser().parse_args(['--ray']); assert 'ray' not in sys.modules, 'ray imported'"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
