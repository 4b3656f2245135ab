"""Issue 18: results/run_seeds.py trains and tests several seeds of a study case (separate
gridsim-train / gridsim-eval processes), and results/summarize.py tabulates the group per seed and
as mean ± sd beside the integral and hold baselines."""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "results"
PNG = b"\x89PNG\r\n\x1a\n"


def _module(name):
    spec = importlib.util.spec_from_file_location(f"results_{name}", RESULTS / f"{name}.py")
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def test_run_seeds_and_summary(server, tmp_path):
    root = tmp_path / "seeds"
    cmd = [sys.executable, str(RESULTS / "run_seeds.py"), "--target", server, "--out-root", str(root), "--name", "tiny", "--seeds", "3", "4",
           "--episodes", "3", "--disturbance", "test90", "--", "--reward", "deviation", "--eval-every", "1", "--eval-episodes", "2"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    g = root / "tiny"
    doc = json.loads((g / "seeds.json").read_text())
    assert doc["seeds"] == [3, 4] and doc["episodes"] == 3 and doc["train_args"][-4:] == ["--eval-every", "1", "--eval-episodes", "2"]
    for seed in (3, 4):
        run = g / f"s{seed}"
        t = json.loads((run / "train_summary.json").read_text())
        assert t["args"]["seed"] == seed and t["episodes"] == 3 and len(t["evaluations"]) == 3
        for sub in ("eval", "eval-last"):
            s = json.loads((run / sub / "summary.json").read_text())
            assert s["baseline_kind"] == "integral" and "--disturbance" in s["eval_args"] and "test90" in s["eval_args"]
        d = json.loads((run / "eval" / "details.json").read_text())
        assert Path(d["checkpoint"]).name == "actor_best.pt"
        assert Path(json.loads((run / "eval-last" / "details.json").read_text())["checkpoint"]).name == "actor.pt"
    # Different seeds, different agents (and the same deterministic baselines).
    s3, s4 = (json.loads((g / f"s{k}" / "eval-last" / "summary.json").read_text()) for k in (3, 4))
    assert s3["agent"] != s4["agent"] and s3["baselines"] == s4["baselines"]
    # Done seeds are not trained again (seed 3 alone: only its tests run again).
    mtime = (g / "s3" / "actor.pt").stat().st_mtime_ns
    again = cmd[: cmd.index("--seeds") + 1] + ["3"] + cmd[cmd.index("--seeds") + 3 :]
    r = subprocess.run(again, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and (g / "s3" / "actor.pt").stat().st_mtime_ns == mtime
    assert json.loads((g / "s3" / "train_summary.json").read_text())["episodes"] == 3

    summarize = _module("summarize")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        summarize.seed_group_tables(g)
    text = buf.getvalue()
    assert "tiny" in text and "run_seeds.py" in text
    final8 = [s["agent"]["8"]["final_vm"] for s in (json.loads((g / f"s{k}" / "eval" / "summary.json").read_text()) for k in (3, 4))]
    assert summarize.mean_sd(final8) in text  # the mean ± sd row of bus 8
    assert "±" in summarize.mean_sd(final8)
    assert f"integral law (Ki {s3['integral']['ki']:g}/s)" in text and "held Vrefs" in text
    assert f"{s3['baselines']['integral']['8']['final_vm']:.4f}" in text
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        summarize.groups_table([g])
    side = buf.getvalue()
    assert "| tiny | (9) | 2 |" in side and summarize.mean_sd(final8) in side and "integral law" in side
    summarize.seed_group_figures(g)
    for f in ("reward.png", "voltages.png"):
        assert (g / f).read_bytes()[:8] == PNG


def test_mean_sd():
    summarize = _module("summarize")
    assert summarize.mean_sd([1.0, 2.0, 3.0], ".2f") == "2.00 ± 1.00"
    assert summarize.mean_sd([0.5], ".1f") == "0.5"
    assert summarize.mean_sd([None, float("nan")]) == "-"
