"""A script that never closes its GridSimClient exits at once.

It used to hang forever at interpreter exit when it ended within about a second of connecting:
the client's readiness wait (channel.subscribe) left grpc's connectivity-polling thread running,
the interpreter's shutdown froze that thread while it held the channel's lock, and the channel's
`__del__` then waited for the lock. Each script here runs in its own interpreter and must exit
within a few seconds (its import takes about one).
"""

import subprocess
import sys

import pytest

SCRIPT = """
import sys
from gridsim_client import GridSimClient
client = GridSimClient(sys.argv[1], wait_for_server=sys.argv[2] == "wait", connect_timeout=10)
if sys.argv[3] == "call":
    client.list_cases()
print("done", flush=True)
"""  # ...and ends without client.close()


@pytest.mark.parametrize("wait", ["fail-fast", "wait"])
def test_unclosed_client_exits_promptly(server, wait):
    # Several at once: the hang depended on timing, and it hit nearly every run.
    procs = [subprocess.Popen([sys.executable, "-c", SCRIPT, server, wait, call], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for call in ("", "call", "", "call")]
    hung = []
    for p in procs:
        try:
            out, err = p.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
            hung.append(p.args[-1])
            continue
        assert p.returncode == 0 and out.strip() == "done", f"exit {p.returncode}:\n{out}\n{err}"
    assert not hung, f"{len(hung)} of {len(procs)} scripts did not exit within 20 s (hung at interpreter exit)"
