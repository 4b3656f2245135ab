"""A thin client of the `gridsim.v1.GridSim` service (see `proto/gridsim/v1/gridsim.proto`).

`GridSimClient` wraps the generated stub: one method per RPC, the messages of
`gridsim_client.pb` in and out, and gRPC errors turned into `GridSimError`s whose message says
what went wrong (the server's own text, which names the case, bus or field). Errors are told apart
by status code and the server's `gridsim-error-reason` metadata (proto/README.md), never by their
text: `GridSimConnectionError` (UNAVAILABLE: no server, connection lost), `UnknownCaseError`,
`UnknownSessionError` (NOT_FOUND), else `GridSimError` with `.code` and `.reason`.

    from gridsim_client import GridSimClient
    with GridSimClient("127.0.0.1:50051") as c:
        r = c.reset("ieee9", seed=1)
        s = c.step(r.session_id, [1.05, 1.05])
        print(s.reward, s.info.reward_components)
        c.close_session(r.session_id)

Many sessions step in one call with `step_batch` (the server steps them in parallel), and
`snapshot` / `reset(snapshot_id=...)` branch an episode from a saved state.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import grpc

from ._proto.gridsim.v1 import gridsim_pb2 as pb
from ._proto.gridsim.v1 import gridsim_pb2_grpc as pb_grpc

__all__ = [
    "DEFAULT_TARGET",
    "GridSimClient",
    "GridSimError",
    "GridSimConnectionError",
    "REASON_KEY",
    "UnknownCaseError",
    "UnknownSessionError",
    "pb",
    "reset_request",
    "wait_for_server",
]

DEFAULT_TARGET = "127.0.0.1:50051"


#: The metadata key of the server's error reason ("UNKNOWN_CASE", "UNKNOWN_SESSION", ...: the
#: list is in proto/README.md), sent with every error status of the server's own checks.
REASON_KEY = "gridsim-error-reason"
#: The metadata key of the scenario field an INVALID_SCENARIO error is about (e.g.
#: "disturbance.bus_fault.bus").
FIELD_KEY = "gridsim-error-field"


class GridSimError(RuntimeError):
    """An RPC failed. `code` is the gRPC status code (None when no call was made); `reason` the
    server's error reason (`REASON_KEY` metadata; "" when it sent none); `field` the scenario
    field an INVALID_SCENARIO error is about (`FIELD_KEY` metadata; "" otherwise)."""

    def __init__(self, message: str, code: grpc.StatusCode | None = None, reason: str = "", field: str = ""):
        super().__init__(message)
        self.code = code
        self.reason = reason
        self.field = field


class GridSimConnectionError(GridSimError, ConnectionError):
    """No gridsim server answers at the target. `detail`: what failed, without the advice around
    it (e.g. "StepBatch: Socket closed")."""

    def __init__(self, message: str, code: grpc.StatusCode | None = None, reason: str = "", detail: str = ""):
        super().__init__(message, code, reason)
        self.detail = detail


class UnknownCaseError(GridSimError, ValueError):
    """The server has no case of that name."""


class UnknownSessionError(GridSimError, LookupError):
    """The server has no such session (closed, reaped after being idle, or never created)."""


#: grpc.health.v1.Health/Check, which every gridsim-server serves (also with --auth-token). The
#: request is an empty HealthCheckRequest (service "": the server as a whole), sent as raw bytes
#: so that the client needs no health stubs.
_HEALTH_CHECK = "/grpc.health.v1.Health/Check"


def _metadata_of(e: grpc.RpcError, wanted: str) -> str:
    metadata = e.trailing_metadata() if hasattr(e, "trailing_metadata") else None
    for key, value in metadata or ():
        if key == wanted:
            return value.decode() if isinstance(value, bytes) else str(value)
    return ""


def _reason_of(e: grpc.RpcError) -> str:
    return _metadata_of(e, REASON_KEY)


_CODES = {c.value[0]: c for c in grpc.StatusCode}


def _no_server_message(target: str, detail: str) -> str:
    return (
        f"no gridsim server at {target} ({detail}); start one with "
        f"`gridsim-server --listen {target}` or pass another --target"
    )


def reset_request(
    case: str = "",
    seed: int = 0,
    *,
    session_id: str = "",
    preset: str = "",
    scenario: pb.Scenario | None = None,
    reward: pb.RewardConfig | None = None,
) -> pb.ResetRequest:
    """A ResetRequest as `GridSimClient.reset` builds it (seed taken modulo 2**64); the
    vector environment sends several at once."""
    req = pb.ResetRequest(case=case, seed=int(seed) % (1 << 64), session_id=session_id, preset=preset)
    if scenario is not None:
        req.scenario.CopyFrom(scenario)
    if reward is not None:
        req.reward.CopyFrom(reward)
    return req


class GridSimClient:
    """Direct RPC access to a gridsim server.

    target: "HOST:PORT". connect_timeout: seconds to wait for the connection at construction.
    A refused connection fails at once, unless wait_for_server is true: then the client keeps
    retrying for connect_timeout seconds (for a server that is still starting, e.g. in compose).
    timeout: deadline of each call, s (None: no deadline).
    token: bearer token for a server started with --auth-token. root_certificates: PEM bytes to
    connect with TLS (a server started with --tls-cert); None: plaintext.
    """

    def __init__(
        self,
        target: str = DEFAULT_TARGET,
        *,
        connect_timeout: float = 10.0,
        wait_for_server: bool = False,
        timeout: float | None = 600.0,
        token: str | None = None,
        root_certificates: bytes | None = None,
    ):
        self.target = target
        self.timeout = timeout
        self._metadata = (("authorization", f"Bearer {token}"),) if token else None
        options = [("grpc.max_receive_message_length", 64 * 1024 * 1024), ("grpc.enable_http_proxy", 0)]
        if root_certificates is not None:
            creds = grpc.ssl_channel_credentials(root_certificates=root_certificates)
            self._channel = grpc.secure_channel(target, creds, options=options)
        else:
            self._channel = grpc.insecure_channel(target, options=options)
        self._stub = pb_grpc.GridSimStub(self._channel)
        try:
            self._wait_ready(connect_timeout, wait_for_server)
        except BaseException:
            self._channel.close()
            raise

    def _wait_ready(self, timeout: float, wait_for_server: bool) -> None:
        """Waits until a server answers, with one health check: a refused connection fails at
        once, unless wait_for_server (then grpc retries the connection until the deadline).

        Not `channel.subscribe` or `grpc.channel_ready_future`: those start grpc's connectivity
        polling thread, which keeps running for a while after unsubscribing, holding the channel's
        lock in turns. A script that ends then, without closing the client, has that daemon thread
        frozen by the interpreter's shutdown with the lock held, and the channel's `__del__`
        waits for the lock forever. A unary call runs in the calling thread and leaves no thread.
        """
        check = self._channel.unary_unary(_HEALTH_CHECK)  # no serializers: bytes in, bytes out
        try:
            check(b"", timeout=timeout, wait_for_ready=wait_for_server, metadata=self._metadata)
        except grpc.RpcError as e:
            code = e.code() if hasattr(e, "code") else None
            if code == grpc.StatusCode.DEADLINE_EXCEEDED:
                detail = f"nothing answered within {timeout:g} s"
                raise GridSimConnectionError(_no_server_message(self.target, detail), code, detail=detail) from None
            if code == grpc.StatusCode.UNAVAILABLE:
                details = e.details() if hasattr(e, "details") else str(e)
                detail = f"connection refused or unreachable: {details}"
                raise GridSimConnectionError(_no_server_message(self.target, detail), code, detail=detail) from None
            # Any other status is an answer: a server is there (one without the health service
            # says UNIMPLEMENTED; its GridSim calls give their own errors).

    # -- the RPCs -----------------------------------------------------------------------------

    def _call(self, method, request, what: str):
        try:
            return method(request, timeout=self.timeout, metadata=self._metadata)
        except grpc.RpcError as e:
            raise self._error(e, what) from None

    def _future(self, method, request) -> grpc.Future:
        """Starts a call without waiting for it (`_result` waits): several calls in flight on
        the channel run side by side on the server."""
        return method.future(request, timeout=self.timeout, metadata=self._metadata)

    def _result(self, future: grpc.Future, what: str):
        try:
            return future.result()
        except grpc.RpcError as e:
            raise self._error(e, what) from None

    def _error(self, e: grpc.RpcError, what: str) -> GridSimError:
        """The GridSimError for a failed call (grpc.Call carries code() and details())."""
        code = e.code() if hasattr(e, "code") else None
        details = e.details() if hasattr(e, "details") else str(e)
        reason = _reason_of(e)
        # UNAVAILABLE is the transport's (the server answers its own errors with other codes).
        if code == grpc.StatusCode.UNAVAILABLE:
            return GridSimConnectionError(_no_server_message(self.target, f"{what}: {details}"), code, reason, detail=f"{what}: {details}")
        if code == grpc.StatusCode.NOT_FOUND and reason == "UNKNOWN_CASE":
            return UnknownCaseError(details, code, reason)
        if code == grpc.StatusCode.NOT_FOUND and reason == "UNKNOWN_SESSION":
            return UnknownSessionError(f"{what} failed (NOT_FOUND): {details}", code, reason)
        name = code.name if code is not None else "ERROR"
        return GridSimError(f"{what} failed ({name}): {details}", code, reason, field=_metadata_of(e, FIELD_KEY))

    def list_cases(self) -> list[pb.CaseInfo]:
        """The cases the server can simulate, with their default scenarios."""
        return list(self.server_status().cases)

    def server_status(self) -> pb.ListCasesResponse:
        """The whole ListCases answer: the cases, the sessions and snapshots held (and their
        limits and memory), and the server's simulation threads."""
        return self._call(self._stub.ListCases, pb.ListCasesRequest(), "ListCases")

    def reset(
        self,
        case: str = "",
        seed: int = 0,
        *,
        session_id: str = "",
        preset: str = "",
        scenario: pb.Scenario | None = None,
        reward: pb.RewardConfig | None = None,
        snapshot_id: str = "",
    ) -> pb.ResetResponse:
        """Starts an episode (a new session, or restarts `session_id`).

        With `snapshot_id` the episode continues from that snapshot (see `snapshot`) instead of
        being built: `case` may be given (it must be the snapshot's), `seed`, `preset`,
        `scenario` and `reward` must not.
        """
        req = pb.ResetRequest(case=case, seed=int(seed) % (1 << 64), session_id=session_id, preset=preset, snapshot_id=snapshot_id)
        if scenario is not None:
            req.scenario.CopyFrom(scenario)
        if reward is not None:
            req.reward.CopyFrom(reward)
        what = f"Reset from snapshot '{snapshot_id}'" if snapshot_id else f"Reset of case '{case}'"
        return self._call(self._stub.Reset, req, what)

    def step(self, session_id: str, action: Sequence[float] | Iterable[float]) -> pb.StepResponse:
        """Sets the controlled generators' Vref (absolute, pu) and simulates one agent step."""
        req = pb.StepRequest(session_id=session_id, action=[float(a) for a in action])
        return self._call(self._stub.Step, req, "Step")

    def step_batch(self, items: Iterable[tuple[str, Sequence[float]]]) -> list[pb.StepResponse | GridSimError]:
        """Steps many sessions in one call: `items` are (session_id, action) pairs, each session
        at most once. Returns one result per item, in order: its StepResponse, or a GridSimError
        (with `code`) for an item that failed alone (unknown session, bad action, episode over,
        a session named twice). Raises GridSimError only when the whole call fails."""
        items = list(items)
        req = pb.StepBatchRequest(steps=[pb.StepRequest(session_id=sid, action=[float(a) for a in action]) for sid, action in items])
        reply = self._call(self._stub.StepBatch, req, f"StepBatch of {len(items)} items")
        if len(reply.results) != len(items):
            raise GridSimError(f"StepBatch returned {len(reply.results)} results for {len(items)} items")
        out: list[pb.StepResponse | GridSimError] = []
        for k, ((sid, _), r) in enumerate(zip(items, reply.results)):
            if r.code == 0:
                out.append(r.response)
            else:
                code = _CODES.get(r.code, grpc.StatusCode.UNKNOWN)
                out.append(GridSimError(f"StepBatch item {k} (session '{sid}') failed ({code.name}): {r.message}", code))
        return out

    def snapshot(self, session_id: str) -> pb.SnapshotResponse:
        """Saves a copy of the session's whole state; `reset(snapshot_id=...)` continues from it.
        The snapshot lives until `delete_snapshot` (or the server exits)."""
        return self._call(self._stub.Snapshot, pb.SnapshotRequest(session_id=session_id), f"Snapshot of session '{session_id}'")

    def delete_snapshot(self, snapshot_id: str) -> None:
        """Frees a snapshot."""
        self._call(self._stub.DeleteSnapshot, pb.DeleteSnapshotRequest(snapshot_id=snapshot_id), f"DeleteSnapshot of '{snapshot_id}'")

    def observe(self, session_id: str) -> pb.ObserveResponse:
        """The session's observation and full state, without advancing it."""
        return self._call(self._stub.Observe, pb.ObserveRequest(session_id=session_id), "Observe")

    def close_session(self, session_id: str) -> None:
        """Ends a session and frees its simulation."""
        self._call(self._stub.CloseSession, pb.CloseSessionRequest(session_id=session_id), "CloseSession")

    # -- lifetime -----------------------------------------------------------------------------

    def close(self) -> None:
        """Closes the channel."""
        self._channel.close()

    def __enter__(self) -> "GridSimClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def wait_for_server(target: str, timeout: float, *, token: str | None = None, root_certificates: bytes | None = None, poll_s: float = 0.5) -> float:
    """Waits until a gridsim server answers at `target` (a server being restarted), for at most
    `timeout` seconds; returns the seconds waited, or raises GridSimConnectionError.

    Each try is a fresh channel with its own subchannel (`grpc.use_local_subchannel_pool`) and a
    fail-fast health check, every `poll_s` seconds: a channel that saw the server die backs off
    its reconnections exponentially (to 2 minutes), and would notice the new server late.
    """
    import time

    t0 = time.monotonic()
    deadline = t0 + max(0.0, timeout)
    options = [("grpc.use_local_subchannel_pool", 1), ("grpc.enable_http_proxy", 0)]
    metadata = (("authorization", f"Bearer {token}"),) if token else None
    last = ""
    while True:
        channel = grpc.secure_channel(target, grpc.ssl_channel_credentials(root_certificates=root_certificates), options=options) if root_certificates is not None else grpc.insecure_channel(target, options=options)
        try:
            channel.unary_unary(_HEALTH_CHECK)(b"", timeout=max(0.1, min(2.0, deadline - time.monotonic())), metadata=metadata)
            return time.monotonic() - t0
        except grpc.RpcError as e:
            code = e.code() if hasattr(e, "code") else None
            if code not in (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED):
                return time.monotonic() - t0  # an answer (e.g. UNIMPLEMENTED): a server is there
            last = e.details() if hasattr(e, "details") else str(e)
        finally:
            channel.close()
        if time.monotonic() + poll_s > deadline:
            detail = f"no server came back within {timeout:g} s (last try: {last})"
            raise GridSimConnectionError(_no_server_message(target, detail), grpc.StatusCode.UNAVAILABLE, detail=detail)
        time.sleep(poll_s)
