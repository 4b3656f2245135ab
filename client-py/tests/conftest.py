"""Fixtures: the real gridsim-server binary on a free loopback port, for the whole session.

The binary is $GRIDSIM_SERVER_BIN if set; otherwise target/debug/gridsim-server, brought up to date
by `cargo test -p gridsim --no-run --test integration` at the repository root (when that fails and
an older binary exists, that one is used with a warning), started with `--listen 127.0.0.1:0`.

Why that command and not `cargo build --bin gridsim-server`: a `cargo test` turns on the
dev-dependencies (criterion), which enable more features of shared crates (serde, regex-automata),
so the binary `cargo test` builds differs from `cargo build`'s, and after the Rust suite a
`cargo build` would recompile serde, everything on top of it and gridsim (minutes on 2 cores).
Building the server the way `cargo test` does (the dev profile, the same features) makes it a
no-op after the Rust suite, and no release (fat-LTO) build is needed.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import warnings
from pathlib import Path

import pytest

from gridsim_client._server import LocalServer

REPO = Path(__file__).resolve().parents[2]
SERVER_BIN = REPO / "target" / "debug" / "gridsim-server"


def _server_binary() -> Path:
    env = os.environ.get("GRIDSIM_SERVER_BIN")
    if env:
        return Path(env)
    cargo = shutil.which("cargo")
    if cargo is None:
        if SERVER_BIN.is_file():
            return SERVER_BIN
        pytest.fail("gridsim-server is not built and cargo is not on PATH (set GRIDSIM_SERVER_BIN)")
    r = subprocess.run([cargo, "test", "-p", "gridsim", "--no-run", "--test", "integration"], cwd=REPO, capture_output=True, text=True)
    if r.returncode != 0:
        if SERVER_BIN.is_file():
            warnings.warn(f"cargo build of gridsim-server failed; testing the existing {SERVER_BIN}:\n{r.stderr[-2000:]}")
        else:
            pytest.fail(f"cargo build of gridsim-server failed:\n{r.stderr[-4000:]}")
    return SERVER_BIN


@pytest.fixture(scope="session")
def server_bin() -> Path:
    return _server_binary()


@pytest.fixture(scope="session")
def server(server_bin):
    """The target ("127.0.0.1:PORT") of a gridsim-server running for the test session."""
    srv = LocalServer(server_bin, args=["--session-idle-timeout", "120"]).start()
    try:
        yield srv.target
    finally:
        srv.stop()


@pytest.fixture
def free_port() -> int:
    """A loopback port nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def no_figures(monkeypatch):
    """gridsim-eval without its two figures, for tests that check its other outputs: the figures
    are most of an evaluation's time (about 2.5 s of 3 s on a loaded 2-core machine), and
    test_train_eval.py::test_eval_writes_its_files checks them. gridsim-eval looks the plotting
    functions up in gridsim_client.plots when it runs."""
    import gridsim_client.plots as plots

    monkeypatch.setattr(plots, "plot_voltages", lambda *a, **k: None)
    monkeypatch.setattr(plots, "plot_vref", lambda *a, **k: None)
