"""The commands answer --help and argument errors without importing torch, matplotlib or Ray
(issue 20: they used to load torch and matplotlib first, a second or more before printing a line).
Each check runs in a fresh interpreter, so that what this test session imported does not count."""

import subprocess
import sys

import pytest

HEAVY = ("torch", "matplotlib", "ray", "tensorboard", "gridsim_client.agents.ddpg")

SCRIPT = """
import sys
from gridsim_client.cli import {main}
try:
    code = {main}({argv!r})
except SystemExit as e:
    code = e.code
print("exit", code, file=sys.stderr)
print(sorted(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)
"""


def _run(main: str, argv: list[str]) -> tuple[str, list[str]]:
    r = subprocess.run([sys.executable, "-c", SCRIPT.format(main=main, argv=argv, heavy=HEAVY)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    return r.stdout + "\n".join(lines[:-2]), lines[-2:]


@pytest.mark.parametrize("main,prog", [("train_main", "gridsim-train"), ("eval_main", "gridsim-eval")])
def test_help_does_not_import_torch_or_matplotlib(main, prog):
    out, (code, loaded) = _run(main, ["--help"])
    assert out.startswith(f"usage: {prog}"), out
    assert code == "exit 0"
    assert loaded == "[]", f"{prog} --help imported {loaded}"


def test_train_help_lists_the_agent_options():
    # The DDPG options come from Args (agents/args.py, no torch), with their docstrings.
    out, _ = _run("train_main", ["--help"])
    out = " ".join(out.split())  # argparse wraps the help text
    assert "--exploration-noise" in out and "initial standard deviation" in out and "(default 1.6)" in out


@pytest.mark.parametrize("argv", [["--episodes", "many"], ["--reward", "bogus"], ["--num-envs", "two"]])
def test_argument_errors_do_not_import_torch(argv):
    out, (code, loaded) = _run("train_main", argv)
    assert code == "exit 2", out
    assert "error" in out
    assert loaded == "[]", f"gridsim-train {' '.join(argv)} imported {loaded}"
