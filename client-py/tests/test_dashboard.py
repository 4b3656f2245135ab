"""The server's HTTP side (`gridsim-server --http`) against the real binary: /metrics parsed by
Prometheus' own text parser with the counts checked against the steps made here, and the
dashboard in a real browser (headless Chromium: scripts/ensure-chromium.sh installs Debian's
package) while a session steps. The browser's screenshot is saved as a test artefact
($GRIDSIM_ARTIFACT_DIR, default <repo>/target/test-artifacts/dashboard.png); docs/dashboard.png
is a copy of it."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from prometheus_client.parser import text_string_to_metric_families

from gridsim_client import GridSimClient
from gridsim_client._server import LocalServer

REPO = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(os.environ.get("GRIDSIM_ARTIFACT_DIR", REPO / "target" / "test-artifacts"))
TOKEN = "dash-token"


@pytest.fixture(scope="module")
def http_server(server_bin):
    """(gRPC target, HTTP base URL) of a server with --http and a bearer token."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = LocalServer(server_bin, args=["--http", f"127.0.0.1:{port}", "--auth-token", TOKEN, "--session-idle-timeout", "120"]).start()
    try:
        yield srv.target, f"http://127.0.0.1:{port}"
    finally:
        srv.stop()


def fetch(url: str, token: str | None = TOKEN) -> tuple[int, str]:
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


def samples(base: str) -> dict[tuple[str, tuple], float]:
    """Every sample of /metrics, keyed by (sample name, sorted label pairs)."""
    status, text = fetch(base + "/metrics")
    assert status == 200, text
    out = {}
    for family in text_string_to_metric_families(text):
        for s in family.samples:
            out[(s.name, tuple(sorted(s.labels.items())))] = s.value
    return out


def test_metrics_count_the_steps_made(http_server):
    target, base = http_server
    status, body = fetch(base + "/healthz", token=None)
    assert status == 200 and json.loads(body)["status"] == "serving"
    assert fetch(base + "/metrics", token=None)[0] == 401

    before = samples(base)
    steps = lambda m: m.get(("gridsim_steps_total", (("case", "ieee9"),)), 0.0)  # noqa: E731
    resets = lambda m: m.get(("gridsim_resets_total", (("case", "ieee9"),)), 0.0)  # noqa: E731
    with GridSimClient(target, token=TOKEN) as c:
        r = c.reset("ieee9", seed=4)
        vref = [b.initial_vref for b in r.action_bounds]
        for _ in range(12):
            c.step(r.session_id, vref)
        with pytest.raises(Exception):
            c.step("not-a-session", vref)
        c.close_session(r.session_id)
    after = samples(base)
    assert steps(after) - steps(before) == 12
    assert resets(after) - resets(before) == 1
    assert after[("gridsim_sessions_closed_total", ())] - before.get(("gridsim_sessions_closed_total", ()), 0.0) == 1
    assert after[("gridsim_step_duration_seconds_count", (("case", "ieee9"),))] - before.get(("gridsim_step_duration_seconds_count", (("case", "ieee9"),)), 0.0) == 12
    key = ("gridsim_rpc_errors_total", (("code", "NotFound"), ("method", "Step")))
    assert after[key] - before.get(key, 0.0) == 1
    # The histogram's buckets are cumulative and end with +Inf = count.
    inf = after[("gridsim_step_duration_seconds_bucket", (("case", "ieee9"), ("le", "+Inf")))]
    assert inf == after[("gridsim_step_duration_seconds_count", (("case", "ieee9"),))]
    assert after[("process_resident_memory_bytes", ())] > 1e6


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def chromium(browser: str, url: str, *extra: str) -> str:
    """Runs headless Chromium on `url` for 3 s of the page's (virtual) time; returns stdout."""
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run", "--hide-scrollbars",
           "--virtual-time-budget=3000", "--window-size=1280,940", *extra, url]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{r.stderr[-3000:]}"
    return r.stdout


def chart_points(dom: str, chart: str) -> int:
    m = re.search(r'<svg[^>]*id="' + chart + r'"[^>]*>', dom)
    assert m, f"no #{chart} in the page:\n{dom[:3000]}"
    return int(re.search(r'data-points="(\d+)"', m.group(0)).group(1))


def test_dashboard_in_a_browser(http_server):
    browser = find_chromium()
    if browser is None:
        msg = "headless Chromium is missing: scripts/ensure-chromium.sh installs it"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    target, base = http_server
    with GridSimClient(target, token=TOKEN) as c:
        # The watched session: a simple integral law on the Vrefs pulls the voltages back into
        # the band after the load step (something to look at); a second session holds its Vrefs.
        r = c.reset("ieee9", seed=7, preset="case4")
        sid = r.session_id
        vref = np.array([b.initial_vref for b in r.action_bounds])
        obs = np.array(r.observation.values)
        other = c.reset("ieee9", seed=8)
        hold = [b.initial_vref for b in other.action_bounds]

        def step_watched(n: int) -> None:
            nonlocal vref, obs
            for _ in range(n):
                vref = np.clip(vref + 0.5 * (1.0 - obs.min()), 0.9, 1.3)
                obs = np.array(c.step(sid, vref).observation.values)
                c.step(other.session_id, hold)

        url = f"{base}/?token={TOKEN}&session={sid}"
        step_watched(8)
        first = chromium(browser, url, "--dump-dom")
        assert f'data-session-id="{sid}"' in first and f'data-session-id="{other.session_id}"' in first, first[:3000]
        assert chart_points(first, "voltage-chart") == 9  # the reset and 8 steps
        assert chart_points(first, "action-chart") == 9
        assert first.count("<polyline") == 3 + 2  # buses 5, 6, 8; generators 2, 3
        assert "ieee9" in first and "vm_bus8" in first and "vref_bus3_1" in first

        step_watched(14)
        second = chromium(browser, url, "--dump-dom")
        assert chart_points(second, "voltage-chart") == 23 > chart_points(first, "voltage-chart")
        row = re.search(r'<tr[^>]*data-session-id="' + sid + r'"[^>]*>(.*?)</tr>', second).group(1)
        cells = re.findall(r"<td>(.*?)</td>", row)
        assert cells[1] == "ieee9" and cells[3] == "22", cells  # case, step

        # Without the token the page gets nothing.
        assert fetch(f"{base}/?session={sid}", token=None)[0] == 401

        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shot = ARTIFACTS / "dashboard.png"
        shot.unlink(missing_ok=True)
        chromium(browser, url, f"--screenshot={shot}")
        assert shot.stat().st_size > 10_000
        assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
