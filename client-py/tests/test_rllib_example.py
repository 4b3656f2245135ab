"""examples/rllib_sac.py (RLlib's SAC, new API stack, 2 env runners on GridSimEnv unchanged) runs one
training iteration against the real gridsim-server binary, each env runner with its own server.

RLlib is the `rllib` extra, not in the default install (it pins gymnasium to its own version), so
the example runs in a subprocess with a Python that has it: this one, or $GRIDSIM_RLLIB_PYTHON.
Without one the test is skipped with that reason.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rllib_sac.py"


def _rllib_python() -> str | None:
    for py in (os.environ.get("GRIDSIM_RLLIB_PYTHON"), sys.executable):
        if py and subprocess.run([py, "-c", "import ray.rllib.algorithms.sac"], capture_output=True).returncode == 0:
            return py
    return None


def test_rllib_sac_example_trains_one_iteration(server_bin, tmp_path):
    py = _rllib_python()
    if py is None:
        pytest.skip("RLlib is not installed here (the `rllib` extra, which pins gymnasium, is not in the default install); set GRIDSIM_RLLIB_PYTHON to a Python with it")
    env = {**os.environ, "GRIDSIM_SERVER_BIN": str(server_bin), "PYTHONPATH": os.pathsep.join(p for p in (str(EXAMPLE.parents[1] / "src"), os.environ.get("PYTHONPATH")) if p)}
    r = subprocess.run([py, str(EXAMPLE), "--iterations", "1", "--num-cpus", "2"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-4000:]
    [last] = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")][-1:]
    assert last["iteration"] == 1 and last["env_steps"] >= 100, last
