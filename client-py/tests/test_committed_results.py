"""The committed study results (results/, issue 7) re-run: gridsim-eval with a committed actor
checkpoint and the `eval_args` of its summary.json must give that summary again."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from gridsim_client.evaluate import main as eval_main

RESULTS = Path(__file__).resolve().parents[2] / "results"
# The 9-bus runs (the embedded case; the 2000-bus runs need the third-party data and minutes).
IEEE9_RUNS = sorted(p.parent.parent for p in (RESULTS / "ieee9").glob("*/eval/summary.json"))


def _close(a, b, path="") -> None:
    """Equal, floats to 1e-6 (torch's float32 kernels may round differently on another CPU)."""
    if isinstance(a, float) or isinstance(b, float):
        assert a is not None and b is not None and math.isclose(a, b, rel_tol=0, abs_tol=1e-6), f"{path}: {a} != {b}"
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def test_the_9bus_results_are_committed():
    if not IEEE9_RUNS and not os.environ.get("CI"):
        pytest.skip("no committed results under results/ieee9")
    assert {p.name for p in IEEE9_RUNS} >= {"case1-deviation", "case2-history", "case3-rate", "case4-rate-timevarying"}
    for run in IEEE9_RUNS:
        for f in ("actor.pt", "returns.csv", "reward.png", "train_summary.json", "eval/eval.csv", "eval/voltages.png", "eval/vref.png"):
            assert (run / f).is_file(), run / f


@pytest.mark.parametrize("run", IEEE9_RUNS, ids=[p.name for p in IEEE9_RUNS])
def test_gridsim_eval_reproduces_the_committed_summary(release_server, run, tmp_path):
    # The committed summaries come from the release binary (see conftest.release_server).
    committed = json.loads((run / "eval" / "summary.json").read_text())
    args = ["--target", release_server, "--checkpoint", str(run / "actor.pt"), "--out", str(tmp_path)] + committed["eval_args"]
    assert eval_main(args) == 0
    _close(json.loads((tmp_path / "summary.json").read_text()), committed, "summary")
