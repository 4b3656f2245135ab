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

import numpy as np
import pytest
import torch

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


def test_runner_collects_what_single_environments_give(server):
    # An env runner (no Ray needed to build one) steps its episodes on one GridSimVectorEnv; each
    # episode must be what a GridSimEnv of its own gives for the same server seed (the plain
    # run's episode_server_seed), actor and noise, also in a partial collection (2 episodes on 3
    # environments: the third one idles).
    from gridsim_client import GridSimEnv
    from gridsim_client.agents.ddpg import Actor, episode_server_seed, seed_everything
    from gridsim_client.ray_train import EnvRunner, RunnerConfig

    seed, short = 11, {"max_steps": 8}
    seed_everything(seed)
    actor = Actor(3, 2)
    weights = actor.state_dict()
    config = RunnerConfig(target=server, case_dirs=[], case="ieee9", preset="", scenario_override=short, reward={}, token=None, num_envs=3, hidden=32, obs_loc=1.0, obs_scale=0.05)
    runner = EnvRunner(config, 0)
    try:
        collections = [([0, 1, 2], [0.5, 0.4, 0.3]), ([3, 4], [0.2, 0.1])]
        results = [runner.collect(weights, episodes, noises, seed) for episodes, noises in collections]
    finally:
        runner.close()
    env = GridSimEnv(server, scenario=short)
    try:
        for (episodes, noises), res in zip(collections, results):
            alone = []  # per episode: its transitions, played alone
            for j, noise in zip(episodes, noises):
                obs, info = env.reset(options={"server_seed": episode_server_seed(seed, j)})
                rng = np.random.default_rng([seed, j, 1])
                steps, done = [], bool(info["terminated"])
                while not done:
                    with torch.no_grad():
                        a = actor(torch.as_tensor(obs[None]))[0].numpy()
                    a += rng.normal(0.0, noise * actor.action_scale.numpy())
                    a = np.clip(a, -1.0, 1.0).astype(np.float32)
                    next_obs, r, term, trunc, _ = env.step(a)
                    steps.append((obs, a, r, next_obs, float(term)))
                    obs, done = next_obs, term or trunc
                alone.append(steps)
            eps = res["episodes"]
            assert [e["episode"] for e in eps] == episodes
            assert [e["server_seed"] for e in eps] == [episode_server_seed(seed, j) for j in episodes]
            assert [e["length"] for e in eps] == [len(s) for s in alone]
            assert [e["ret"] for e in eps] == pytest.approx([sum(t[2] for t in s) for s in alone], rel=1e-6)
            # The batch is step-major: at step k, the transitions of the episodes still running.
            expected = [s[k] for k in range(max(len(s) for s in alone)) for s in alone if k < len(s)]
            tr = res["transitions"]
            assert len(tr["rewards"]) == len(expected)
            for name, col in zip(("obs", "actions", "rewards", "next_obs", "terminated"), range(5)):
                np.testing.assert_allclose(tr[name], np.array([t[col] for t in expected]), rtol=1e-5, atol=1e-6, err_msg=name)
    finally:
        env.close()


def test_ray_run_with_two_workers(local_ray, server_bin, tmp_path):
    out = tmp_path / "ray"
    tb = tmp_path / "tb"
    before = _server_pids(server_bin)
    code = train_main(["--ray", "--workers", "2", "--num-envs", "2", "--case", "ieee9", "--episodes", "6", "--seed", "3", "--out", str(out), "--no-progress",
                       "--tensorboard", str(tb), "--eval-every", "3", "--eval-episodes", "2"])
    assert code == 0
    for f in FILES:
        assert (out / f).is_file(), f
    rows = _rows(out)
    assert [int(r["episode"]) for r in rows] == list(range(1, 7))
    # 50 steps, or fewer when the simulation diverged (an episode of heavy exploration noise may).
    assert all(int(r["length"]) == 50 or (0 < int(r["length"]) < 50 and r["terminated"] == "1") for r in rows)
    # The plain run's six episodes (server seeds), in arrival order; episode j's noise is 1.6 * 0.99^j, as in a plain run.
    from gridsim_client.agents.ddpg import episode_server_seed

    assert sorted(int(r["server_seed"]) for r in rows) == sorted(episode_server_seed(3, j) for j in range(6))
    assert sorted(float(r["noise"]) for r in rows) == pytest.approx(sorted(1.6 * 0.99**j for j in range(6)))
    s = json.loads((out / "train_summary.json").read_text())
    assert s["episodes"] == 6 and s["steps_this_run"] == sum(int(r["length"]) for r in rows) > 250
    assert s["worker_restarts"] == [] and s["workers_lost"] == []
    assert s["ray"]["workers"] == 2 and s["ray"]["num_envs"] == 2 and s["ray"]["own_servers"] is True
    started = s["ray"]["workers_at_start"]
    assert len({w["pid"] for w in started}) == 2 and len({w["target"] for w in started}) == 2  # two servers
    assert s["time_s"]["simulation"] > 0 and s["time_s"]["of_which_learner_updates"] > 0
    # --eval-every 3: two evaluations of the 2 held-out episodes (the plain run's), in the summary
    # and in TensorBoard, with the training scalars.
    assert [e["after_episodes"] for e in s["evaluations"]] == [3, 6] and all(len(e["returns"]) == 2 for e in s["evaluations"])
    # The best of them is kept (issue 18): actor_best.pt, taken after that evaluation's episodes.
    best = max(s["evaluations"], key=lambda e: e["mean_return"])
    assert s["best_eval"] == best and best["mean_return"] == pytest.approx(np.mean(best["returns"]))
    assert "actor_best.pt" in s["files"] and load_actor(out / "actor_best.pt")[1]["episodes"] == best["after_episodes"]
    from tensorboard.backend.event_processing import event_accumulator

    acc = event_accumulator.EventAccumulator(str(tb))
    acc.Reload()
    assert [e.step for e in acc.Scalars("train/episode_return")] == list(range(1, 7))
    assert [e.value for e in acc.Scalars("train/episode_return")] == pytest.approx([float(r["return"]) for r in rows], rel=1e-6)
    assert [e.step for e in acc.Scalars("eval/return_mean")] == [3, 6]
    assert [e.value for e in acc.Scalars("eval/return_mean")] == pytest.approx([float(np.mean(e["returns"])) for e in s["evaluations"]], rel=1e-6)
    assert acc.Scalars("train/critic_loss")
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
    # load without it (and without torch, which the runners and the learner import when they start).
    code = "import sys, gridsim_client, gridsim_client.train as t, gridsim_client.ray_train; t.build_parser().parse_args(['--ray']); loaded = [m for m in ('ray', 'torch') if m in sys.modules]; assert not loaded, f'{loaded} imported'"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
