"""Bad arguments and a missing server give clear errors."""

import shutil
import time
from pathlib import Path

import grpc
import pytest

from gridsim_client import GridSimClient, GridSimConnectionError, GridSimEnv, GridSimError, UnknownCaseError, UnknownSessionError
from gridsim_client._server import LocalServer
from gridsim_client.cli import eval_main, train_main

REPO = Path(__file__).resolve().parents[2]


def test_unknown_case(server):
    with pytest.raises(UnknownCaseError, match=r"unknown case 'nope' \(cases: ieee9") as e:
        GridSimEnv(server, case="nope")
    assert (e.value.code, e.value.reason) == (grpc.StatusCode.NOT_FOUND, "UNKNOWN_CASE")


def test_unknown_session_by_code_and_reason(server):
    with GridSimClient(server) as c:
        with pytest.raises(UnknownSessionError, match="nope") as e:
            c.step("nope", [1.0, 1.0])
        assert (e.value.code, e.value.reason) == (grpc.StatusCode.NOT_FOUND, "UNKNOWN_SESSION")
        with pytest.raises(UnknownSessionError):
            c.close_session("nope")
    # An environment whose session was reaped opens another on reset.
    env = GridSimEnv(server)
    try:
        env._session = "reaped-session"
        env.reset(seed=0)
        assert env.session_id not in ("", "reaped-session")
    finally:
        env.close()


def _typo_case(root):
    """Typo9: the IEEE 9-bus case with 'IEEET1' misspelt 'IEET1' in its first exciter record."""
    case = root / "Typo9"
    case.mkdir()
    ieee9 = REPO / "cases" / "ieee9"
    for f in ("ieee9.raw", "scenario.toml"):
        shutil.copy(ieee9 / f, case / f)
    (case / "ieee9.dyr").write_text((ieee9 / "ieee9.dyr").read_text().replace("'IEEET1'", "'IEET1'", 1))
    return case


def test_case_that_fails_to_load_is_not_a_missing_server(server_bin, tmp_path, capsys):
    case = _typo_case(tmp_path)
    with LocalServer(server_bin, args=["--case-dir", str(tmp_path)]) as srv:
        with pytest.raises(GridSimError) as e:
            GridSimEnv(srv.target, case="Typo9")
        assert not isinstance(e.value, GridSimConnectionError), e.value
        assert (e.value.code, e.value.reason) == (grpc.StatusCode.FAILED_PRECONDITION, "CASE_LOAD_FAILED")
        msg = str(e.value)
        assert f"{case / 'ieee9.dyr'}:" in msg and "'IEET1'" in msg and "did you mean 'IEEET1'" in msg, msg
        assert "no gridsim server" not in msg
        # The commands say the same, in one line.
        assert train_main(["--target", srv.target, "--case", "Typo9", "--episodes", "1", "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert "gridsim-train: error: " in err and "FAILED_PRECONDITION" in err and "IEET1" in err, err
        assert "no gridsim server" not in err and "Traceback" not in err
        # The server and its other cases are unharmed.
        GridSimEnv(srv.target).close()


def test_server_down(free_port):
    t = time.monotonic()
    with pytest.raises(GridSimConnectionError, match=f"no gridsim server at 127.0.0.1:{free_port}"):
        GridSimEnv(f"127.0.0.1:{free_port}")
    assert time.monotonic() - t < 5, "a refused connection should fail fast"
    with pytest.raises(ConnectionError):
        GridSimClient(f"127.0.0.1:{free_port}", connect_timeout=2)


def test_train_cli_server_down(free_port, tmp_path, capsys):
    code = train_main(["--target", f"127.0.0.1:{free_port}", "--episodes", "1", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert f"gridsim-train: error: no gridsim server at 127.0.0.1:{free_port}" in err
    assert "Traceback" not in err


def test_train_cli_unknown_case(server, tmp_path, capsys):
    assert train_main(["--target", server, "--case", "nope", "--episodes", "1", "--out", str(tmp_path)]) == 2
    assert "gridsim-train: error: unknown case 'nope'" in capsys.readouterr().err


def test_train_cli_bad_reward(capsys):
    with pytest.raises(SystemExit) as e:
        train_main(["--reward", "nope"])
    assert e.value.code == 2
    assert "invalid choice: 'nope'" in capsys.readouterr().err


def test_eval_cli_missing_checkpoint(server, tmp_path, capsys):
    assert eval_main(["--target", server, "--checkpoint", str(tmp_path / "none.pt"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err


def test_wait_for_server_retries_until_it_listens(server_bin, free_port):
    import subprocess
    import threading


    procs = []

    def start_late():
        time.sleep(1.0)
        procs.append(subprocess.Popen([str(server_bin), "--listen", f"127.0.0.1:{free_port}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    threading.Thread(target=start_late, daemon=True).start()
    try:
        with GridSimClient(f"127.0.0.1:{free_port}", wait_for_server=True, connect_timeout=20) as c:
            assert any(ci.name == "ieee9" for ci in c.list_cases())
    finally:
        for p in procs:
            p.terminate()
            p.wait(10)


def test_bearer_token(server_bin):
    from gridsim_client import GridSimError
    from gridsim_client._server import LocalServer

    with LocalServer(server_bin, args=["--auth-token", "s3cret"]) as srv:
        with pytest.raises(GridSimError, match="UNAUTHENTICATED"):
            GridSimEnv(srv.target)
        env = GridSimEnv(srv.target, token="s3cret")
        env.reset(seed=0)
        env.close()


def test_console_scripts_are_installed():
    import subprocess
    import sys
    from pathlib import Path

    for name in ("gridsim-train", "gridsim-eval"):
        exe = Path(sys.executable).parent / name
        r = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        assert "--target" in r.stdout and "--out" in r.stdout
