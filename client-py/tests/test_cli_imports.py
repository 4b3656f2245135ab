"""The commands answer --help and argument errors without importing torch, matplotlib or Ray
(issue 20: they used to load torch and matplotlib first, 10-15 s on a loaded 2-core machine before
printing a line). The calls run in one fresh interpreter (so that what this test session imported
does not count), one after the other; the modules loaded are looked at after all of them."""

import json
import subprocess
import sys

import pytest

HEAVY = ("torch", "matplotlib", "ray", "tensorboard", "gridsim_client.agents.ddpg")

CALLS = {
    "train-help": ("train_main", ["--help"]),
    "eval-help": ("eval_main", ["--help"]),
    "bad-episodes": ("train_main", ["--episodes", "many"]),
    "bad-reward": ("train_main", ["--reward", "bogus"]),
    "bad-num-envs": ("train_main", ["--num-envs", "two"]),
    "eval-no-checkpoint": ("eval_main", ["--target", "127.0.0.1:1"]),
}

SCRIPT = """
import contextlib, io, json, sys
from gridsim_client import cli
out = {}
for name, (main, argv) in json.loads(sys.argv[1]).items():
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        try:
            code = getattr(cli, main)(argv)
        except SystemExit as e:
            code = e.code
    out[name] = {"code": code, "output": buf.getvalue()}
out["loaded"] = sorted(m for m in json.loads(sys.argv[2]) if m in sys.modules)
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def calls() -> dict:
    r = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(CALLS), json.dumps(HEAVY)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_no_heavy_module_is_imported(calls):
    assert calls["loaded"] == [], f"--help and argument errors imported {calls['loaded']}"


@pytest.mark.parametrize("name,prog", [("train-help", "gridsim-train"), ("eval-help", "gridsim-eval")])
def test_help(calls, name, prog):
    assert calls[name]["code"] == 0
    assert calls[name]["output"].startswith(f"usage: {prog}"), calls[name]["output"]


def test_train_help_lists_the_agent_options(calls):
    # The DDPG options come from Args (agents/args.py, no torch), with their docstrings.
    out = " ".join(calls["train-help"]["output"].split())  # argparse wraps the help text
    assert "--exploration-noise" in out and "initial standard deviation" in out and "(default 1.6)" in out


@pytest.mark.parametrize("name,says", [("bad-episodes", "--episodes: invalid int value"), ("bad-reward", "--reward: invalid choice"), ("bad-num-envs", "--num-envs: invalid int value"),
                                       ("eval-no-checkpoint", "the following arguments are required: --checkpoint")])
def test_argument_errors(calls, name, says):
    assert calls[name]["code"] == 2
    assert says in calls[name]["output"], calls[name]["output"]
