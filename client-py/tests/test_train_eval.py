"""gridsim-train and gridsim-eval end to end (3 episodes), resume, and the summary's schema."""

import csv
import json

import numpy as np
import pytest
import torch

from gridsim_client.agents.ddpg import load_actor
from gridsim_client.cli import eval_main, train_main

PNG = b"\x89PNG\r\n\x1a\n"


def _returns(path):
    with open(path) as f:
        return [float(r["return"]) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def trained(server, tmp_path_factory):
    out = tmp_path_factory.mktemp("train")
    code = train_main(["--target", server, "--case", "ieee9", "--episodes", "3", "--reward", "history", "--c3", "0.2", "--seed", "5", "--out", str(out), "--no-progress"])
    assert code == 0
    return out


def test_train_writes_its_files(trained):
    for f in ("actor.pt", "checkpoint.pt", "returns.csv", "reward.png", "train_summary.json"):
        assert (trained / f).is_file(), f
    assert (trained / "reward.png").read_bytes()[:8] == PNG
    rows = list(csv.DictReader((trained / "returns.csv").read_text().splitlines()))
    assert [int(r["episode"]) for r in rows] == [1, 2, 3]
    assert all(int(r["length"]) == 50 for r in rows)
    assert float(rows[1]["noise"]) == pytest.approx(1.6 * 0.99)
    s = json.loads((trained / "train_summary.json").read_text())
    assert s["episodes"] == 3 and s["reward"]["kind"] == "REWARD_KIND_EQ12" and s["reward"]["c3"] == 0.2
    t = s["time_s"]
    assert t["simulation"] > 0 and t["learning"] > 0 and t["of_which_server_simulating"] <= t["simulation"]
    actor, meta = load_actor(trained / "actor.pt")
    assert meta["case"] == "ieee9" and meta["monitored_buses"] == [5, 6, 8]
    a = actor(torch.ones(1, 3))
    assert a.shape == (1, 2) and bool((a.abs() <= 1).all())


def test_training_is_reproducible_and_resumable(server, trained, tmp_path):
    common = ["--target", server, "--reward", "history", "--c3", "0.2", "--seed", "5", "--no-progress"]
    # Same seed, same returns.
    assert train_main(common + ["--episodes", "3", "--out", str(tmp_path / "again")]) == 0
    np.testing.assert_array_equal(_returns(tmp_path / "again" / "returns.csv"), _returns(trained / "returns.csv"))
    # Two episodes, then resume to three: the same as three in one go.
    assert train_main(common + ["--episodes", "2", "--out", str(tmp_path / "part")]) == 0
    assert train_main(["--target", server, "--episodes", "3", "--resume", str(tmp_path / "part" / "checkpoint.pt"), "--no-progress"]) == 0
    np.testing.assert_array_equal(_returns(tmp_path / "part" / "returns.csv"), _returns(trained / "returns.csv"))
    a1, _ = load_actor(tmp_path / "part" / "actor.pt")
    a2, _ = load_actor(trained / "actor.pt")
    for p1, p2 in zip(a1.state_dict().values(), a2.state_dict().values()):
        assert torch.equal(p1, p2)
    # Another seed, other returns.
    assert train_main(["--target", server, "--seed", "6", "--episodes", "1", "--out", str(tmp_path / "other"), "--no-progress"]) == 0
    assert _returns(tmp_path / "other" / "returns.csv")[0] != _returns(trained / "returns.csv")[0]


def test_eval_writes_its_files(server, trained, tmp_path):
    out = tmp_path / "eval"
    assert eval_main(["--target", server, "--case", "ieee9", "--checkpoint", str(trained / "actor.pt"), "--out", str(out)]) == 0
    for f in ("summary.json", "details.json", "eval.csv", "voltages.png", "vref.png"):
        assert (out / f).is_file(), f
    assert (out / "voltages.png").read_bytes()[:8] == PNG
    s = json.loads((out / "summary.json").read_text())
    assert list(s)[:5] == ["case", "eval_args", "monitored_buses", "agent", "baseline"]
    assert s["baseline_kind"] == "hold" and s["baseline"] == s["baselines"]["hold"] and set(s["baselines"]) == {"hold", "integral"}
    assert s["case"] == "ieee9" and s["monitored_buses"] == [5, 6, 8]
    assert s["eval_args"][:4] == ["--case", "ieee9", "--disturbance", "case4"]
    assert all(isinstance(x, str) for x in s["eval_args"])
    for run in (s["agent"], s["baseline"], s["baselines"]["integral"]):
        assert list(run) == ["5", "6", "8"]
        for m in run.values():
            assert set(m) == {"final_vm", "min_vm", "time_to_band_s", "total_variation_pu", "peak_rate_pu_per_s"}
            assert 0 <= m["peak_rate_pu_per_s"] <= m["total_variation_pu"] + 1e-12
            assert 0.5 < m["min_vm"] <= m["final_vm"] + 1e-12
            assert m["time_to_band_s"] is None or m["time_to_band_s"] >= 0
    # The study's case 4 leaves bus 5 below the band without control.
    assert s["baseline"]["5"]["time_to_band_s"] is None
    rows = list(csv.DictReader((out / "eval.csv").read_text().splitlines()))
    assert {r["run"] for r in rows} == {"agent", "baseline", "integral"} and len(rows) == 3 * 51
    assert set(rows[0]) >= {"t_s", "vm_bus5", "vm_bus6", "vm_bus8", "vref_bus2_1", "vref_bus3_1", "reward"}
    base = [r for r in rows if r["run"] == "baseline"]
    assert len({(r["vref_bus2_1"], r["vref_bus3_1"]) for r in base}) == 1, "the baseline holds Vref"
    # eval_args reproduce the evaluation.
    out2 = tmp_path / "eval2"
    assert eval_main(["--target", server, "--checkpoint", str(trained / "actor.pt"), "--out", str(out2)] + s["eval_args"]) == 0
    assert json.loads((out2 / "summary.json").read_text()) == s


def test_eval_disturbance_specs(server, trained, tmp_path, no_figures):
    out = tmp_path / "e"
    assert eval_main(["--target", server, "--checkpoint", str(trained / "checkpoint.pt"), "--disturbance", "5:6:40,15:8:20", "--steps", "15", "--out", str(out)]) == 0
    d = json.loads((out / "details.json").read_text())
    assert [(x["bus"], x["delta_q_mvar"]) for x in d["disturbances"]] == [(6, 40.0), (8, 20.0)]
    s = json.loads((out / "summary.json").read_text())
    assert "--steps" in s["eval_args"]
    assert eval_main(["--target", server, "--checkpoint", str(trained / "actor.pt"), "--disturbance", "random:8", "--seed", "3", "--steps", "5", "--out", str(out)]) == 0
    d = json.loads((out / "details.json").read_text())
    assert [x["bus"] for x in d["disturbances"]] == [8]
    assert eval_main(["--target", server, "--checkpoint", str(trained / "actor.pt"), "--disturbance", "bogus", "--out", str(out)]) == 2


def test_commands_start_a_local_server(server_bin, trained, tmp_path, monkeypatch, capsys, no_figures):
    monkeypatch.setenv("GRIDSIM_SERVER_BIN", str(server_bin))
    assert eval_main(["--checkpoint", str(trained / "actor.pt"), "--steps", "3", "--out", str(tmp_path)]) == 0
    assert "no --target given: started" in capsys.readouterr().err
