"""The short version of the soak (bench/soak.py, issue 17): concurrent 9-bus sessions with clients
that disconnect mid-episode, bad requests mixed in and idle sessions left to the reaper, on a
server of its own (a 2.5 s --session-idle-timeout: the reaper acts within the test, and a busy
machine does not make a working session look idle)."""

from __future__ import annotations

import csv
import importlib.util
import json
import sys
from pathlib import Path

import grpc

REPO = Path(__file__).resolve().parents[2]


def _soak():
    name = "gridsim_bench_soak"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, REPO / "bench" / "soak.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


def test_soak_short(server_bin, tmp_path, capsys):
    soak = _soak()
    # 8 sessions x 30 steps, episodes of 10 steps (so that Steps after an episode's end are
    # tried), 3 requests in 10 bad; the RSS goal is not what this short run checks (generous).
    rc = soak.main(["--server", str(server_bin), "--no-2000", "--sessions", "8", "--steps", "30", "--episode-steps", "10", "--idle-timeout", "2.5", "--bad-rate", "0.3", "--settle", "1", "--rss-tolerance", "1.0", "--no-plot", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    s = json.loads((tmp_path / "soak.json").read_text())
    assert s["unexpected_errors"] == [], out
    assert rc == 0, out

    # Every kind of bad request was sent and every one got its expected code and reason.
    kinds = set(soak.BAD_REQUESTS) | {"episode_over"}
    assert set(s["bad_requests"]) == kinds
    for kind, v in s["bad_requests"].items():
        assert v["sent"] > 0, kind
        assert v["as_expected"] == v["sent"], (kind, v)

    # Every role ran; the sessions left without CloseSession (2 disconnects, 1 idle) were reaped.
    assert s["sessions_by_role"] == {"normal": 5, "disconnect": 1, "disconnect_inflight": 1, "idle": 1}
    assert s["reaper"]["left_without_close"] == 3
    assert s["reaper"]["found_gone"] == 3
    assert s["reaper"]["server_sessions_after"] == 0
    assert s["idle_sessions_found_reaped"] == 1
    assert sum(s["inflight_disconnect_outcomes"].values()) == 1

    # The 5 normal sessions did their 30 good steps each (more come from the others).
    lat = s["latency"]["ieee9"]
    assert s["steps"] >= 5 * 30
    assert lat["steps"] > 0 and 0 < lat["step_ms_p50"] <= lat["step_ms_p99"]
    assert s["episodes"] >= 5 * 3  # 30 steps in episodes of 10

    # The RSS curve: every sample in the CSV, baseline and peak measured.
    r = s["rss_kib"]
    assert 0 < r["start"] and 0 < r["baseline_after_warmup"] <= r["peak"]
    with open(tmp_path / "soak-rss.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == r["samples"] > 0
    assert {"start", "load", "settle-end"} <= {row["phase"] for row in rows}
    assert max(int(row["rss_kib"]) for row in rows) == r["peak"]


def test_soak_reports_a_wrong_code(server_bin, tmp_path):
    """The checks are not vacuous: expecting the wrong code for NaN actions makes them unexpected
    errors (and the soak not ok)."""
    soak = _soak()
    expected = dict(soak.BAD_REQUESTS)
    expected["action_nan"] = (grpc.StatusCode.NOT_FOUND, "UNKNOWN_SESSION")
    cfg = soak.SoakConfig(sessions=2, steps=15, big_case=None, idle_timeout=2.5, bad_rate=0.5, settle_s=0.5, out=tmp_path, plot=False, expected=expected)
    s = soak.soak(server_bin, cfg, log=lambda *a: None)
    nan = s["bad_requests"]["action_nan"]
    assert nan["sent"] > 0 and nan["as_expected"] == 0
    wrong = [e for e in s["unexpected_errors"] if e["what"] == "bad request 'action_nan'"]
    assert len(wrong) == nan["sent"]
    assert all(e["code"] == "INVALID_ARGUMENT" and e["reason"] == "INVALID_ACTION" for e in wrong)
    assert len(s["unexpected_errors"]) == len(wrong)  # nothing else went wrong
    assert s["ok"] is False
