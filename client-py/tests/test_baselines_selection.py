"""Issue 18: `gridsim-eval --baseline hold|integral` (the integral law on the watched voltages,
beside the held Vrefs, in every evaluation) and `gridsim-train --eval-every K` keeping the best
actor of the held-out evaluations (actor_best.pt)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from gridsim_client.agents.ddpg import episode_server_seed, evaluate, load_actor
from gridsim_client.cli import eval_main, train_main
from gridsim_client.env import GridSimEnv
from gridsim_client.evaluate import INTEGRAL_KI, INTEGRAL_SIGNAL, IntegralController
from gridsim_client.train import eval_server_seeds

RESULTS = Path(__file__).resolve().parents[2] / "results"
ACTOR = RESULTS / "ieee9" / "case1-deviation" / "actor.pt"


def test_integral_controller_law():
    c = IntegralController(0.5, vmin=[0.9, 0.9], vmax=[1.3, 1.1], dt=2.0, target=1.0, signal="min")
    c.reset([1.0, 1.05])
    # min V 0.95: each Vref += 0.5 * 2 * 0.05; the second one stops at its bound.
    np.testing.assert_allclose(c([0.97, 0.95, 0.99]), [1.05, 1.1])
    np.testing.assert_allclose(c([np.nan, 0.9]), [1.05, 1.1])  # a non-finite measurement holds
    np.testing.assert_allclose(c([1.1, 1.1]), [0.95, 1.0])  # above the target: down again (no wind-up at the bound)
    m = IntegralController(1.0, vmin=[0.9], vmax=[1.3], dt=1.0, signal="mean")
    m.reset([1.0])
    np.testing.assert_allclose(m([0.9, 1.0]), [1.05])
    with pytest.raises(ValueError):
        IntegralController(1.0, [0.9], [1.3], 1.0, signal="max")


def _csv(path):
    out = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            out.setdefault(r["run"], []).append(r)
    return out


@pytest.mark.skipif(not ACTOR.is_file(), reason="no committed 9-bus actor")
def test_eval_reports_both_baselines(server, tmp_path, no_figures):
    common = ["--target", server, "--checkpoint", str(ACTOR), "--disturbance", "test90"]
    assert eval_main(common + ["--baseline", "integral", "--out", str(tmp_path / "i")]) == 0
    assert eval_main(common + ["--out", str(tmp_path / "h")]) == 0
    si = json.loads((tmp_path / "i" / "summary.json").read_text())
    sh = json.loads((tmp_path / "h" / "summary.json").read_text())
    assert si["baseline_kind"] == "integral" and sh["baseline_kind"] == "hold"
    assert si["baseline"] == si["baselines"]["integral"] and sh["baseline"] == sh["baselines"]["hold"]
    # The same three runs either way; only which baseline is "baseline" differs.
    assert si["agent"] == sh["agent"] and si["baselines"] == sh["baselines"] and si["returns"] == sh["returns"]
    ki, signal = INTEGRAL_KI["ieee9"], INTEGRAL_SIGNAL["ieee9"]
    assert signal == "mean"
    assert si["integral"] == {"ki": ki, "signal": signal, "target_pu": 1.0}
    assert si["eval_args"][-6:] == ["--baseline", "integral", "--ki", repr(ki), "--integral-signal", signal]
    hold, integ = si["baselines"]["hold"], si["baselines"]["integral"]
    # +90 Mvar at bus 8: held Vrefs leave 5 and 8 outside the band; the tuned integral law brings
    # every monitored bus back into it and lifts the minimum.
    assert hold["8"]["time_to_band_s"] is None and hold["5"]["time_to_band_s"] is None
    for b in ("5", "6", "8"):
        assert integ[b]["time_to_band_s"] is not None and 0.98 <= integ[b]["final_vm"] <= 1.02
        assert integ[b]["min_vm"] >= hold[b]["min_vm"] - 1e-9
    d = json.loads((tmp_path / "i" / "details.json").read_text())
    assert d["return"]["baseline"] == d["return"]["integral"] == si["returns"]["integral"]
    assert d["return"]["hold"] == si["returns"]["hold"] and d["return"]["agent"] == si["returns"]["agent"]
    # eval.csv: the integral run's Vrefs follow the law on the logged voltages, step by step.
    rows = _csv(tmp_path / "i" / "eval.csv")
    assert set(rows) == {"agent", "baseline", "hold"} and all(len(r) == 51 for r in rows.values())
    strip = lambda rs: [{k: v for k, v in r.items() if k != "run"} for r in rs]  # noqa: E731
    assert strip(rows["hold"]) == strip(_csv(tmp_path / "h" / "eval.csv")["baseline"])
    assert strip(rows["baseline"]) == strip(_csv(tmp_path / "h" / "eval.csv")["integral"])
    vm = np.array([[float(r[f"vm_bus{b}"]) for b in (5, 6, 8)] for r in rows["baseline"]])
    vref = np.array([[float(r["vref_bus2_1"]), float(r["vref_bus3_1"])] for r in rows["baseline"]])
    expected = np.clip(vref[:-1] + ki * 1.0 * (1.0 - vm[:-1].mean(axis=1, keepdims=True)), 0.9, 1.3)
    np.testing.assert_allclose(vref[1:], expected, atol=2e-6)
    assert vref[1:].max() > vref[0].max() + 0.05  # it did move
    # The law of the issue (0.5 * (1 - min V) each second): bus 8, the lowest, ends at 1.000 pu,
    # and bus 6 above the band (a common raise of both Vrefs cannot hold all three).
    assert eval_main(common + ["--baseline", "integral", "--ki", "0.5", "--integral-signal", "min", "--out", str(tmp_path / "m")]) == 0
    sm = json.loads((tmp_path / "m" / "summary.json").read_text())
    assert sm["integral"] == {"ki": 0.5, "signal": "min", "target_pu": 1.0}
    assert sm["baselines"]["integral"]["8"]["final_vm"] == pytest.approx(1.0, abs=5e-4)
    assert sm["baselines"]["integral"]["6"]["final_vm"] > 1.02 and sm["baselines"]["integral"]["6"]["time_to_band_s"] is None
    assert sm["baselines"]["hold"] == hold and sm["agent"] == si["agent"]


def _train_seeds(path):
    with open(path) as f:
        return [int(r["server_seed"]) for r in csv.DictReader(f)]


def test_train_keeps_the_best_evaluated_actor(server, tmp_path):
    out = tmp_path / "run"
    common = ["--target", server, "--case", "ieee9", "--seed", "4", "--no-progress", "--eval-every", "2", "--eval-episodes", "3"]
    assert train_main(common + ["--episodes", "6", "--out", str(out)]) == 0
    for f in ("actor.pt", "actor_best.pt", "checkpoint.pt", "returns.csv", "reward.png", "train_summary.json"):
        assert (out / f).is_file(), f
    s = json.loads((out / "train_summary.json").read_text())
    evs = s["evaluations"]
    assert [e["after_episodes"] for e in evs] == [2, 4, 6]
    assert all(len(e["returns"]) == 3 and e["mean_return"] == pytest.approx(np.mean(e["returns"]), abs=1e-12) for e in evs)
    best = max(evs, key=lambda e: e["mean_return"])
    assert s["best_eval"] == best and "actor_best.pt" in s["files"] and s["eval_every"] == 2
    # Held-out seeds: fixed for the run seed, none of them a training episode's.
    seeds = eval_server_seeds(4, 3)
    assert s["eval_server_seeds"] == seeds
    assert not set(seeds) & set(_train_seeds(out / "returns.csv"))
    assert _train_seeds(out / "returns.csv") == [episode_server_seed(4, j) for j in range(6)]
    # actor_best.pt is the actor that earned the best evaluation: played again on the same
    # episodes it gives the same returns.
    actor, meta = load_actor(out / "actor_best.pt")
    assert meta["episodes"] == best["after_episodes"] and meta["selected_by"]["eval_mean_return"] == best["mean_return"]
    env = GridSimEnv(server, case="ieee9")
    try:
        again = evaluate(env, actor, seeds)
    finally:
        env.close()
    np.testing.assert_allclose(again, best["returns"], rtol=1e-9, atol=1e-9)
    last, _ = load_actor(out / "actor.pt")
    if best["after_episodes"] != 6:
        assert any(not torch.equal(p, q) for p, q in zip(actor.state_dict().values(), last.state_dict().values()))
    # Resumed from episode 4 to 6: the same evaluations (the checkpoint carries the earlier ones).
    part = tmp_path / "part"
    assert train_main(common + ["--episodes", "4", "--checkpoint-every", "2", "--out", str(part)]) == 0
    assert train_main(["--target", server, "--episodes", "6", "--resume", str(part / "checkpoint.pt"), "--no-progress", "--eval-every", "2", "--eval-episodes", "3"]) == 0
    s2 = json.loads((part / "train_summary.json").read_text())
    assert s2["evaluations"] == evs and s2["best_eval"] == best
    # Without --eval-every: no actor_best.pt, no evaluation keys (the outputs of before).
    plain = tmp_path / "plain"
    assert train_main(["--target", server, "--case", "ieee9", "--seed", "4", "--no-progress", "--episodes", "1", "--out", str(plain)]) == 0
    assert not (plain / "actor_best.pt").exists()
    assert "evaluations" not in json.loads((plain / "train_summary.json").read_text())
