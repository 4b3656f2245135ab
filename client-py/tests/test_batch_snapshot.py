"""The client's StepBatch and snapshot methods against the real server (the `server` fixture)."""

from __future__ import annotations

import grpc
import pytest

from gridsim_client import GridSimClient, GridSimError, pb


@pytest.fixture
def client(server):
    with GridSimClient(server) as c:
        yield c


def _aref(r: pb.ResetResponse) -> list[float]:
    return [b.initial_vref for b in r.action_bounds]


def _trace(s: pb.StepResponse) -> tuple:
    return (tuple(s.observation.values), s.reward, s.terminated, s.truncated, s.info.step, tuple(s.info.applied_action))


def test_step_batch_matches_separate_steps_and_bad_items_fail_alone(client):
    seeds = [11, 12, 13]
    single = [client.reset("ieee9", seed=s) for s in seeds]
    batched = [client.reset("ieee9", seed=s) for s in seeds]
    try:
        for k in range(4):
            actions = [[a + 0.01 * k * (j + 1) for a in _aref(r)] for j, r in enumerate(single)]
            want = [_trace(client.step(r.session_id, a)) for r, a in zip(single, actions)]
            got = client.step_batch([(r.session_id, a) for r, a in zip(batched, actions)])
            assert all(isinstance(g, pb.StepResponse) for g in got), got
            assert [_trace(g) for g in got] == want

        good = batched[0].session_id
        aref = _aref(batched[0])
        out = client.step_batch([(good, aref), ("no-such-session", aref), (batched[1].session_id, [1.0]), (batched[2].session_id, [float("nan"), 1.0]), (good, aref)])
        assert isinstance(out[0], pb.StepResponse) and out[0].info.step == 5
        codes = [o.code if isinstance(o, GridSimError) else None for o in out]
        assert codes == [None, grpc.StatusCode.NOT_FOUND, grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.INVALID_ARGUMENT]
        assert "item 1 (session 'no-such-session')" in str(out[1]) and "NOT_FOUND" in str(out[1])
        assert "expected 2 values" in str(out[2])
        assert "steps[4]" in str(out[4]) and "steps[0]" in str(out[4])
        assert client.step_batch([]) == []
        assert client.server_status().threads >= 1
    finally:
        for r in single + batched:
            client.close_session(r.session_id)


def test_snapshot_reset_continues_exactly_and_delete(client):
    # The case 4 preset: load changes at 5, 20 and 35 s; the snapshot at 10 s is before two of them.
    r = client.reset("ieee9", preset="case4")
    aref = _aref(r)
    for _ in range(5):
        client.step(r.session_id, aref)
    snap = client.snapshot(r.session_id)
    assert snap.snapshot_id and snap.step == 5 and abs(snap.time_s - 10.0) < 1e-9
    assert snap.memory_bytes > 1_000
    actions = [[a + 0.002 * k for a in aref] for k in range(30)]
    original = [_trace(client.step(r.session_id, a)) for a in actions]

    branch = client.reset(snapshot_id=snap.snapshot_id)
    assert branch.session_id != r.session_id
    assert branch.observation.step == 5 and [d.time_s for d in branch.disturbances] == [5.0, 20.0, 35.0]
    assert [_trace(client.step(branch.session_id, a)) for a in actions] == original
    # The named session restarted from it, with the case named: the same again.
    again = client.reset("IEEE9", session_id=r.session_id, snapshot_id=snap.snapshot_id)
    assert again.session_id == r.session_id
    assert [_trace(client.step(r.session_id, a)) for a in actions] == original

    listed = client.server_status()
    assert listed.snapshots >= 1 and listed.snapshot_memory_bytes >= snap.memory_bytes and listed.max_snapshots >= listed.snapshots

    with pytest.raises(GridSimError, match="seed must be unset with snapshot_id") as e:
        client.reset(seed=3, snapshot_id=snap.snapshot_id)
    assert e.value.code == grpc.StatusCode.INVALID_ARGUMENT
    client.delete_snapshot(snap.snapshot_id)
    with pytest.raises(GridSimError, match=f"unknown snapshot '{snap.snapshot_id}'") as e:
        client.reset(snapshot_id=snap.snapshot_id)
    assert e.value.code == grpc.StatusCode.NOT_FOUND
    with pytest.raises(GridSimError, match="DeleteSnapshot") as e:
        client.delete_snapshot(snap.snapshot_id)
    assert e.value.code == grpc.StatusCode.NOT_FOUND
    for sid in (r.session_id, branch.session_id):
        client.close_session(sid)
