#!/usr/bin/env python3
"""Load and soak test of gridsim-server (issue 17, "Load, soak and faults").

    python bench/soak.py                                   # 64 sessions x 1,000 steps, 1 in 8 on ACTIVSg2000
    python bench/soak.py --sessions 16 --steps 200         # a moderate run (2 of the 16 on ACTIVSg2000)
    python bench/soak.py --no-2000 --sessions 8 --steps 30 # the 9-bus case only (what the test runs)

It starts a gridsim-server itself (--server PATH, else $GRIDSIM_SERVER_BIN, PATH, then
target/release or target/debug; the output says which binary), with `--case-dir <parent>` of the
ACTIVSg2000 folder ($GRIDSIM_ACTIVSG2000_DIR, default ../shared/cases/ACTIVSg2000) and a short
`--session-idle-timeout` (--idle-timeout, default 5 s), then:

1. warm-up: one session per case (Reset, a few Steps, CloseSession), so both cases are loaded and
   the server's threads have run; the **baseline RSS** is the median VmRSS over the last second of
   a settle period after it (the RSS at start, before any case was loaded, is reported too);
2. load: N sessions at once, one thread and one gRPC channel each (threads, no process pool); a
   session is on the 2000-bus case when `i % --big-every == --big-every // 2` (1 in 8 by
   default; --no-2000 skips it). Within each case the sessions take roles in a cycle of 8:
   positions 0, 2, 4, 6, 7 `normal` (M good Steps, episodes restarted with Reset(session_id)
   when they end, then CloseSession), 1 `disconnect` (drops its channel between two calls at a
   random step in [M/4, 3M/4], no CloseSession), 5 `disconnect_inflight` (the same, closing the
   channel while a Step is in flight: a CANCELLED call on the client side, or OK if it finished
   first), 3 `idle` (a few Steps, then silence with its channel open: the server's reaper must
   close it; after idle-timeout + two reaper periods + 1 s it sends a Step and expects NOT_FOUND
   / UNKNOWN_SESSION);
3. bad requests, mixed into the running sessions (each Step is replaced by one with probability
   --bad-rate, the kinds in rotation), each checked against its expected status code and
   `gridsim-error-reason` (proto/README.md): see BAD_REQUESTS; after every episode end one Step
   is sent on purpose and must be FAILED_PRECONDITION / EPISODE_OVER;
4. reaper: after the load, it waits until ListCases reports 0 sessions (the disconnected and idle
   ones reaped), checks that every such session id is NOT_FOUND, lets the server settle and takes
   the **end RSS** (median over the last second). Goal: end <= (1 + --rss-tolerance) x baseline.
   With --rounds R, steps 2 to 4 run R times on the same server (an end RSS after each round: a
   leak grows from round to round, memory the allocator keeps for reuse does not); the goal is
   checked on the last round's end.

Meanwhile a thread samples the server's VmRSS (/proc/<pid>/status) every --rss-interval seconds
and the live session count (ListCases) about once a second. Written to --out (default
bench/out/): soak-rss.csv (t_s, rss_kib, sessions: the latest ListCases count, phase, round), soak-rss.png (matplotlib, unless
--no-plot or not installed) and soak.json (the summary: configuration, RSS start/baseline/peak/
end, Step and Reset latency p50/p99 per case as the client sees it and the server's own
simulation time, counts, every bad request kind with sent/as-expected counts, every unexpected
error).

Exit status: 0 when there was no unexpected error and the RSS goal held; 1 otherwise; 2 when the
soak could not run (no server binary, server did not start).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import random
import statistics
import sys
import threading
import time
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO / "client-py" / "src") not in sys.path:
    sys.path.insert(0, str(REPO / "client-py" / "src"))

import grpc  # noqa: E402

from gridsim_client import GridSimClient, GridSimError, pb  # noqa: E402
from gridsim_client._server import LocalServer, find_server_binary  # noqa: E402

OUT = REPO / "bench" / "out"

NOT_FOUND = grpc.StatusCode.NOT_FOUND
INVALID_ARGUMENT = grpc.StatusCode.INVALID_ARGUMENT
FAILED_PRECONDITION = grpc.StatusCode.FAILED_PRECONDITION
CANCELLED = grpc.StatusCode.CANCELLED

#: Every bad request kind and the (code, reason) it must get; reason None: the code alone is
#: checked (StepBatch items carry a code and a message, no reason).
BAD_REQUESTS: dict[str, tuple[grpc.StatusCode, str | None]] = {
    "action_short": (INVALID_ARGUMENT, "INVALID_ACTION"),  # one value fewer than controlled generators
    "action_long": (INVALID_ARGUMENT, "INVALID_ACTION"),  # one value more
    "action_empty": (INVALID_ARGUMENT, "INVALID_ACTION"),  # no value at all
    "action_nan": (INVALID_ARGUMENT, "INVALID_ACTION"),
    "action_inf": (INVALID_ARGUMENT, "INVALID_ACTION"),
    "unknown_session": (NOT_FOUND, "UNKNOWN_SESSION"),  # Step on an id nobody created
    "observe_unknown_session": (NOT_FOUND, "UNKNOWN_SESSION"),
    "close_unknown_session": (NOT_FOUND, "UNKNOWN_SESSION"),
    "unknown_case": (NOT_FOUND, "UNKNOWN_CASE"),  # Reset of a case the server does not have
    "path_case": (NOT_FOUND, "UNKNOWN_CASE"),  # Reset of case "../<case>": names never reach files
    "empty_case": (INVALID_ARGUMENT, "INVALID_ARGUMENT"),  # Reset without case nor session id
    "unknown_preset": (INVALID_ARGUMENT, "INVALID_ARGUMENT"),
    # StepBatch of [own session good, unknown session, own session again, own session NaN]: the
    # call is OK, the items are OK, NOT_FOUND, INVALID_ARGUMENT (named twice), INVALID_ARGUMENT
    # (named twice: the NaN is not even looked at). Checked item by item.
    "batch_mixed": (grpc.StatusCode.OK, None),
}
#: The items of "batch_mixed" after the first (which must be OK).
BATCH_ITEMS_EXPECTED = (NOT_FOUND, INVALID_ARGUMENT, INVALID_ARGUMENT)
#: A Step after the episode ended (sent once after each episode end).
EPISODE_OVER = (FAILED_PRECONDITION, "EPISODE_OVER")

ROLE_CYCLE = ("normal", "disconnect", "normal", "idle", "normal", "disconnect_inflight", "normal", "normal")


@dataclasses.dataclass
class SoakConfig:
    sessions: int = 64
    steps: int = 1000
    small_case: str = "ieee9"
    big_case: str | None = "ACTIVSg2000"  # None: 9-bus only
    big_case_dir: Path | None = None  # the folder of the big case (served with --case-dir <parent>)
    big_every: int = 8
    episode_steps: int | None = None  # a max_steps override for every episode (None: the case's, 50)
    idle_timeout: float = 5.0
    bad_rate: float = 0.05
    seed: int = 0
    call_timeout: float = 300.0
    rss_interval: float = 0.25
    rss_tolerance: float = 0.10
    settle_s: float = 3.0
    rounds: int = 1  # load phases one after the other on the same server (a leak grows per round)
    reap_timeout: float | None = None  # default: 3 x idle timeout + 30 s
    server_args: list[str] = dataclasses.field(default_factory=list)
    out: Path = OUT
    plot: bool = True
    #: The expected outcome of each bad request kind (a test can change one to see the check fail).
    expected: dict = dataclasses.field(default_factory=lambda: dict(BAD_REQUESTS))


# -- RSS sampling ------------------------------------------------------------------------------


def rss_kib(pid: int) -> int | None:
    """VmRSS of a process in KiB (None once it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


class Sampler(threading.Thread):
    """Samples VmRSS every `interval` s; a second thread asks ListCases for the live session
    count about once a second (a ListCases waits for a simulation thread like a Step does, so it
    never delays the RSS samples). Each row has the latest count known then."""

    def __init__(self, pid: int, target: str, interval: float):
        super().__init__(daemon=True, name="rss-sampler")
        self.pid, self.target, self.interval = pid, target, interval
        self.t0 = time.monotonic()
        self.phase = "start"
        self.round = 0
        self.rows: list[tuple[float, int, int | None, str, int]] = []
        self.sessions: int | None = None
        self._halt = threading.Event()
        self._lock = threading.Lock()
        self._counter = threading.Thread(target=self._count, daemon=True, name="session-counter")

    def _count(self) -> None:
        try:
            client = GridSimClient(self.target, timeout=30.0)
        except GridSimError:
            return
        try:
            while not self._halt.is_set():
                try:
                    self.sessions = client.server_status().sessions
                except GridSimError:
                    pass
                self._halt.wait(1.0)
        finally:
            client.close()

    def run(self) -> None:
        self._counter.start()
        while not self._halt.is_set():
            rss = rss_kib(self.pid)
            if rss is None:
                break
            with self._lock:
                self.rows.append((time.monotonic() - self.t0, rss, self.sessions, self.phase, self.round))
            self._halt.wait(self.interval)

    def stop(self) -> None:
        self._halt.set()
        self.join(10)
        self._counter.join(35)

    def set_phase(self, phase: str, rnd: int = 0) -> None:
        self.phase, self.round = phase, rnd

    def now(self) -> float:
        return time.monotonic() - self.t0

    def median_since(self, t: float) -> float | None:
        with self._lock:
            vals = [r[1] for r in self.rows if r[0] >= t]
        return statistics.median(vals) if vals else None

    def peak(self) -> tuple[int, float, str] | None:
        with self._lock:
            if not self.rows:
                return None
            r = max(self.rows, key=lambda r: r[1])
        return r[1], r[0], r[3]

    def snapshot(self) -> list[tuple[float, int, int | None, str, int]]:
        with self._lock:
            return list(self.rows)


# -- the sessions ------------------------------------------------------------------------------


class Tally:
    """What the workers found, shared between their threads."""

    def __init__(self, expected: dict):
        self.lock = threading.Lock()
        self.expected = expected
        self.unexpected: list[dict] = []
        self.bad: dict[str, dict] = {k: {"sent": 0, "as_expected": 0} for k in list(expected) + ["episode_over"]}
        self.step_ms: dict[str, list[float]] = {}
        self.sim_ms: dict[str, list[float]] = {}
        self.reset_ms: dict[str, list[float]] = {}
        self.steps = 0
        self.episodes = 0
        self.terminated = 0
        self.leftover: list[dict] = []  # sessions left to the reaper: {"id", "case", "role"}
        self.roles: dict[str, int] = {}
        self.inflight_outcome: dict[str, int] = {}
        self.idle_checked = 0

    def error(self, worker: str, what: str, detail: str, code=None, reason: str = "") -> None:
        with self.lock:
            self.unexpected.append({"session": worker, "what": what, "code": code.name if code is not None else None, "reason": reason, "detail": detail[:500]})

    def bad_result(self, worker: str, kind: str, code, reason: str, detail: str) -> None:
        if kind == "episode_over":
            want_code, want_reason = EPISODE_OVER
        else:
            want_code, want_reason = self.expected[kind]
        ok = code == want_code and (want_reason is None or reason == want_reason)
        with self.lock:
            self.bad[kind]["sent"] += 1
            if ok:
                self.bad[kind]["as_expected"] += 1
        if not ok:
            got = f"{code.name if code is not None else None}/{reason or '-'}"
            want = f"{want_code.name}/{want_reason or '-'}"
            self.error(worker, f"bad request '{kind}'", f"expected {want}, got {got}: {detail}", code, reason)


def _code_reason(e: Exception) -> tuple[grpc.StatusCode | None, str, str]:
    if isinstance(e, GridSimError):
        return e.code, e.reason, str(e)
    if isinstance(e, grpc.RpcError):
        code = e.code() if hasattr(e, "code") else None
        return code, "", e.details() if hasattr(e, "details") else str(e)
    return None, "", f"{type(e).__name__}: {e}"


def _pct(values: list[float], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


class Worker:
    """One session: its own GridSimClient (own channel), its role, its random stream."""

    def __init__(self, index: int, case: str, role: str, cfg: SoakConfig, target: str, tally: Tally, rnd: int = 0):
        self.index, self.case, self.role, self.cfg, self.target, self.tally = index, case, role, cfg, target, tally
        self.name = f"#{index} {case} {role}" + (f" round {rnd + 1}" if rnd else "")
        self.rng = random.Random((cfg.seed * 1_000_003 + index) * 7919 + rnd)
        self.bad_k = index  # rotation through the bad kinds, offset per session
        self.kinds = list(cfg.expected)
        self.client: GridSimClient | None = None
        self.sid = ""
        self.bounds: list[tuple[float, float, float]] = []  # (min, max, initial) per controlled generator
        self.n_obs = 0

    # helpers

    def _reset(self, first: bool) -> bool:
        seed = self.rng.randrange(1 << 32)
        t = time.perf_counter()
        try:
            scenario = pb.Scenario(max_steps=self.cfg.episode_steps) if self.cfg.episode_steps else None
            r = self.client.reset(self.case if first else "", seed, session_id="" if first else self.sid, scenario=scenario)
        except Exception as e:  # noqa: BLE001
            code, reason, detail = _code_reason(e)
            self.tally.error(self.name, "Reset", detail, code, reason)
            return False
        ms = (time.perf_counter() - t) * 1e3
        self.sid = r.session_id
        self.bounds = [(g.vref_min, g.vref_max, g.initial_vref) for g in r.action_bounds]
        self.n_obs = len(r.observation.values)
        with self.tally.lock:
            self.tally.reset_ms.setdefault(self.case, []).append(ms)
            self.tally.episodes += 1
        if r.terminated:
            self.tally.error(self.name, "Reset", f"episode terminated in its warm-up: {r.termination_reason}")
            return False
        return True

    def _action(self) -> list[float]:
        """The initial Vref of each generator, moved by up to +-0.03 pu (kept in bounds)."""
        return [min(hi, max(lo, v0 + self.rng.uniform(-0.03, 0.03))) for lo, hi, v0 in self.bounds]

    def _step(self) -> pb.StepResponse | None:
        t = time.perf_counter()
        try:
            s = self.client.step(self.sid, self._action())
        except Exception as e:  # noqa: BLE001
            code, reason, detail = _code_reason(e)
            self.tally.error(self.name, "Step", detail, code, reason)
            return None
        ms = (time.perf_counter() - t) * 1e3
        with self.tally.lock:
            self.tally.step_ms.setdefault(self.case, []).append(ms)
            self.tally.sim_ms.setdefault(self.case, []).append(s.info.wall_ms)
            self.tally.steps += 1
        if len(s.observation.values) != self.n_obs:
            self.tally.error(self.name, "Step", f"observation has {len(s.observation.values)} values, Reset gave {self.n_obs}")
        return s

    def _expect_error(self, kind: str, call) -> None:
        try:
            call()
        except Exception as e:  # noqa: BLE001
            code, reason, detail = _code_reason(e)
            self.tally.bad_result(self.name, kind, code, reason, detail)
            return
        self.tally.bad_result(self.name, kind, grpc.StatusCode.OK, "", "the request succeeded")

    def _bad(self) -> bool:
        """Sends the next bad request of the rotation; True when it stepped the session (batch)."""
        kind = self.kinds[self.bad_k % len(self.kinds)]
        self.bad_k += 1
        c, n = self.client, len(self.bounds)
        good = self._action()
        ghost = f"{self.rng.getrandbits(128):032x}"
        if kind == "action_short":
            self._expect_error(kind, lambda: c.step(self.sid, good[: n - 1]))
        elif kind == "action_long":
            self._expect_error(kind, lambda: c.step(self.sid, good + [1.0]))
        elif kind == "action_empty":
            self._expect_error(kind, lambda: c.step(self.sid, []))
        elif kind == "action_nan":
            self._expect_error(kind, lambda: c.step(self.sid, [math.nan] + good[1:]))
        elif kind == "action_inf":
            self._expect_error(kind, lambda: c.step(self.sid, good[:-1] + [math.inf]))
        elif kind == "unknown_session":
            self._expect_error(kind, lambda: c.step(ghost, good))
        elif kind == "observe_unknown_session":
            self._expect_error(kind, lambda: c.observe(ghost))
        elif kind == "close_unknown_session":
            self._expect_error(kind, lambda: c.close_session(ghost))
        elif kind == "unknown_case":
            self._expect_error(kind, lambda: c.reset(f"no-such-case-{self.index}", 1))
        elif kind == "path_case":
            self._expect_error(kind, lambda: c.reset(f"../{self.case}", 1))
        elif kind == "empty_case":
            self._expect_error(kind, lambda: c.reset("", 1))
        elif kind == "unknown_preset":
            self._expect_error(kind, lambda: c.reset(self.case, 1, preset="no_such_preset"))
        elif kind == "batch_mixed":
            return self._bad_batch(kind, good, ghost)
        else:
            raise ValueError(kind)
        return False

    def _bad_batch(self, kind: str, good: list[float], ghost: str) -> bool:
        items = [(self.sid, good), (ghost, good), (self.sid, good), (self.sid, [math.nan] * len(good))]
        try:
            results = self.client.step_batch(items)
        except Exception as e:  # noqa: BLE001
            code, reason, detail = _code_reason(e)
            self.tally.bad_result(self.name, kind, code, reason, "the whole StepBatch failed: " + detail)
            return False
        first = results[0]
        codes = [getattr(r, "code", None) for r in results[1:]]
        if isinstance(first, GridSimError):
            self.tally.bad_result(self.name, kind, first.code, "", f"StepBatch item 0 (own session, good action) failed: {first}")
            return False
        if tuple(codes) != BATCH_ITEMS_EXPECTED:
            got = ", ".join(c.name if c is not None else "OK" for c in codes)
            self.tally.bad_result(self.name, kind, grpc.StatusCode.UNKNOWN, "", f"StepBatch items 1-3: expected {', '.join(c.name for c in BATCH_ITEMS_EXPECTED)}, got {got}")
            return True
        self.tally.bad_result(self.name, kind, grpc.StatusCode.OK, "", "")
        with self.tally.lock:
            self.tally.steps += 1
        self._stepped = first
        return True

    # the roles

    def run(self) -> None:
        try:
            self._run()
        except Exception:  # noqa: BLE001  a bug of the worker itself is an unexpected error too
            self.tally.error(self.name, "worker", traceback.format_exc())
        finally:
            if self.client is not None:
                self.client.close()

    def _run(self) -> None:
        with self.tally.lock:
            self.tally.roles[self.role] = self.tally.roles.get(self.role, 0) + 1
        try:
            self.client = GridSimClient(self.target, timeout=self.cfg.call_timeout)
        except Exception as e:  # noqa: BLE001
            code, reason, detail = _code_reason(e)
            self.tally.error(self.name, "connect", detail, code, reason)
            return
        if not self._reset(first=True):
            return
        m = self.cfg.steps
        if self.role in ("disconnect", "disconnect_inflight"):
            stop_at = self.rng.randint(max(1, m // 4), max(1, (3 * m) // 4))
        elif self.role == "idle":
            stop_at = self.rng.randint(1, max(1, m // 10))
        else:
            stop_at = m
        done = 0
        while done < stop_at:
            self._stepped = None
            if self.rng.random() < self.cfg.bad_rate:
                if not self._bad():
                    continue
                s = self._stepped
                if s is None:  # the batch check failed; its own item's outcome is unknown
                    if not self._reset(first=False):
                        return
                    continue
            else:
                s = self._step()
                if s is None:
                    # An unexpected error: start a fresh episode (a reset failure ends the worker).
                    if not self._reset(first=False):
                        return
                    continue
            done += 1
            if s.terminated or s.truncated:
                with self.tally.lock:
                    self.tally.terminated += int(s.terminated)
                self._expect_error("episode_over", lambda: self.client.step(self.sid, self._action()))
                if not self._reset(first=False):
                    return
        if self.role == "normal":
            try:
                self.client.close_session(self.sid)
            except Exception as e:  # noqa: BLE001
                code, reason, detail = _code_reason(e)
                self.tally.error(self.name, "CloseSession", detail, code, reason)
        elif self.role == "disconnect":
            self._leave()
            self.client.close()
        elif self.role == "disconnect_inflight":
            self._leave()
            req = pb.StepRequest(session_id=self.sid, action=self._action())
            fut = self.client._future(self.client._stub.Step, req)
            self.client.close()
            try:
                fut.result()
                outcome = "OK"
            except grpc.RpcError as e:
                outcome = e.code().name
            with self.tally.lock:
                self.tally.inflight_outcome[outcome] = self.tally.inflight_outcome.get(outcome, 0) + 1
            if outcome not in ("OK", "CANCELLED"):
                self.tally.error(self.name, "Step in flight at disconnect", f"expected CANCELLED (or OK), got {outcome}")
        elif self.role == "idle":
            self._leave()
            period = min(max(self.cfg.idle_timeout / 4, 0.1), 10.0)
            time.sleep(self.cfg.idle_timeout + 2 * period + 1.0)
            self._expect_reaped(self.client, self.sid, self.name)

    def _leave(self) -> None:
        with self.tally.lock:
            self.tally.leftover.append({"id": self.sid, "case": self.case, "role": self.role})

    def _expect_reaped(self, client: GridSimClient, sid: str, who: str) -> None:
        try:
            client.observe(sid)
        except Exception as e:  # noqa: BLE001
            code, reason, detail = _code_reason(e)
            if (code, reason) != (NOT_FOUND, "UNKNOWN_SESSION"):
                self.tally.error(who, "idle session after the reaper", f"expected NOT_FOUND/UNKNOWN_SESSION, got {code}/{reason}: {detail}", code, reason)
            else:
                with self.tally.lock:
                    self.tally.idle_checked += 1
            return
        self.tally.error(who, "idle session after the reaper", f"session {sid} still answers {self.cfg.idle_timeout:g} s + two reaper periods after its last request")


def plan(cfg: SoakConfig) -> list[tuple[str, str]]:
    """(case, role) of each session."""
    out, per_case = [], {}
    for i in range(cfg.sessions):
        big = cfg.big_case is not None and cfg.big_every > 0 and i % cfg.big_every == cfg.big_every // 2
        case = cfg.big_case if big else cfg.small_case
        k = per_case.get(case, 0)
        per_case[case] = k + 1
        out.append((case, ROLE_CYCLE[k % len(ROLE_CYCLE)]))
    return out


def run_sessions(target: str, cfg: SoakConfig, log=print, tally: Tally | None = None, rnd: int = 0) -> Tally:
    """The load phase: every session in its own thread, all at once; returns when all ended."""
    tally = tally if tally is not None else Tally(cfg.expected)
    workers = [Worker(i, case, role, cfg, target, tally, rnd) for i, (case, role) in enumerate(plan(cfg))]
    threads = [threading.Thread(target=w.run, name=f"soak-{w.index}", daemon=True) for w in workers]
    for t in threads:
        t.start()
    t0, last = time.monotonic(), 0.0
    for t in threads:
        while t.is_alive():
            t.join(1.0)
            if time.monotonic() - last >= 15.0:
                last = time.monotonic()
                alive = sum(x.is_alive() for x in threads)
                log(f"  {time.monotonic() - t0:6.0f} s: {tally.steps} steps, {alive} sessions running, {len(tally.unexpected)} unexpected errors")
    return tally


def wait_reaped(target: str, tally: Tally, cfg: SoakConfig, log=print) -> dict:
    """Waits until the server holds no session; checks the sessions left to the reaper are gone."""
    timeout = cfg.reap_timeout if cfg.reap_timeout is not None else 3 * cfg.idle_timeout + 30.0
    t0 = time.monotonic()
    with GridSimClient(target, timeout=30.0) as c:
        left = c.server_status().sessions
        while left > 0 and time.monotonic() - t0 < timeout:
            time.sleep(0.25)
            left = c.server_status().sessions
        waited = time.monotonic() - t0
        if left:
            tally.error("server", "reaper", f"{left} sessions still live {waited:.1f} s after the load ended (idle timeout {cfg.idle_timeout:g} s)")
        gone = 0
        for s in tally.leftover:
            try:
                c.observe(s["id"])
                tally.error(f"{s['case']} {s['role']}", "reaper", f"session {s['id']} (left without CloseSession) still answers Observe")
            except GridSimError as e:
                if (e.code, e.reason) == (NOT_FOUND, "UNKNOWN_SESSION"):
                    gone += 1
                else:
                    tally.error(f"{s['case']} {s['role']}", "reaper", f"Observe of a reaped session: expected NOT_FOUND/UNKNOWN_SESSION, got {e.code}/{e.reason}: {e}", e.code, e.reason)
    log(f"  reaper: {len(tally.leftover)} sessions left without CloseSession, {gone} of them NOT_FOUND; server sessions {left} after {waited:.1f} s")
    return {"left_without_close": len(tally.leftover), "found_gone": gone, "server_sessions_after": left, "waited_s": round(waited, 2)}


def warm_up(target: str, cases: list[str], steps: int = 3, episode_steps: int = 0) -> dict:
    """One episode per case (Reset, a few Steps, CloseSession): loads the cases. It uses the
    scenario the load's sessions use, so the server's warm-up cache (a few simulations per case,
    bounded, kept for the server's life: scenario.rs WarmupCache) holds that scenario's undisturbed
    prefix before the baseline is taken, as it would after the first trainer of a long run."""
    out = {}
    scenario = pb.Scenario(max_steps=episode_steps) if episode_steps else None
    with GridSimClient(target, timeout=600.0) as c:
        for case in cases:
            t = time.perf_counter()
            r = c.reset(case, 1, scenario=scenario)
            load_s = time.perf_counter() - t
            hold = [g.initial_vref for g in r.action_bounds]
            for _ in range(steps):
                c.step(r.session_id, hold)
            c.close_session(r.session_id)
            out[case] = {"first_reset_s": round(load_s, 3)}
    return out


# -- the whole soak ----------------------------------------------------------------------------


def soak(binary: str | Path, cfg: SoakConfig, log=print) -> dict:
    """Starts the server, warms up, runs the load, waits for the reaper, writes the outputs;
    returns the summary (summary["ok"]: no unexpected error and the RSS goal held)."""
    args = ["--session-idle-timeout", f"{cfg.idle_timeout:g}", "--max-sessions", str(max(256, 2 * cfg.sessions + 16))]
    if cfg.big_case is not None:
        if cfg.big_case_dir is None:
            raise ValueError("big_case needs big_case_dir")
        args += ["--case-dir", str(Path(cfg.big_case_dir).parent)]
    args += cfg.server_args
    cases = [cfg.small_case] + ([cfg.big_case] if cfg.big_case else [])
    summary: dict = {
        "server": str(binary),
        "server_args": args,
        "config": {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(cfg).items() if k not in ("expected",)},
        "cores": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "load_average_at_start": list(os.getloadavg()),
    }
    with LocalServer(binary, args=args, startup_timeout=60.0) as srv:
        pid = srv.proc.pid
        sampler = Sampler(pid, srv.target, cfg.rss_interval)
        sampler.start()
        time.sleep(max(0.5, 2 * cfg.rss_interval))
        rss_start = sampler.median_since(0.0)
        with GridSimClient(srv.target) as c:
            summary["server_threads"] = c.server_status().threads
        log(f"server {binary} at {srv.target} (pid {pid}, {summary['server_threads']} simulation threads), RSS at start {rss_start / 1024:.1f} MiB")

        sampler.set_phase("warmup")
        summary["warmup"] = warm_up(srv.target, cases, episode_steps=cfg.episode_steps)
        sampler.set_phase("settle-baseline")
        time.sleep(cfg.settle_s)
        baseline = sampler.median_since(sampler.now() - 1.0)
        log(f"warm-up done ({', '.join(cases)} loaded): baseline RSS {baseline / 1024:.1f} MiB")

        tally = Tally(cfg.expected)
        load_s, end_by_round = 0.0, []
        for rnd in range(cfg.rounds):
            sampler.set_phase("load", rnd)
            t_load = time.monotonic()
            run_sessions(srv.target, cfg, log, tally, rnd)
            load_s += time.monotonic() - t_load
            rss_load_end = rss_kib(pid)
            log(f"load{f' (round {rnd + 1} of {cfg.rounds})' if cfg.rounds > 1 else ''} done in {time.monotonic() - t_load:.1f} s: {tally.steps} steps, {tally.episodes} episodes so far; RSS {rss_load_end / 1024:.1f} MiB")
            sampler.set_phase("reaper", rnd)
            summary["reaper"] = wait_reaped(srv.target, tally, cfg, log)
            sampler.set_phase("settle-end", rnd)
            time.sleep(cfg.settle_s)
            end_by_round.append(sampler.median_since(sampler.now() - 1.0))
        end = end_by_round[-1]
        peak = sampler.peak()
        sampler.stop()
        exit_code_alive = srv.proc.poll()
        if exit_code_alive is not None:
            tally.error("server", "server process", f"the server exited during the soak (code {exit_code_alive}); log:\n{srv.log_tail()}")
        rows = sampler.snapshot()

    ratio = end / baseline if baseline else float("nan")
    rss_ok = ratio <= 1.0 + cfg.rss_tolerance
    summary["rss_kib"] = {
        "start": rss_start,
        "baseline_after_warmup": baseline,
        "baseline_is": "median VmRSS over the last 1 s of a settle period after the warm-up (each case loaded, one episode run and closed)",
        "peak": peak[0] if peak else None,
        "peak_at_s": round(peak[1], 2) if peak else None,
        "peak_phase": peak[2] if peak else None,
        "at_load_end": rss_load_end,
        "end": end,
        "end_is": "median VmRSS over the last 1 s of a settle period after every session was closed or reaped",
        "end_over_baseline": round(ratio, 4),
        "end_by_round": end_by_round,
        "tolerance": cfg.rss_tolerance,
        "goal_met": rss_ok,
        "samples": len(rows),
    }
    latency = {}
    for case in cases:
        st, sim, rs = tally.step_ms.get(case, []), tally.sim_ms.get(case, []), tally.reset_ms.get(case, [])
        latency[case] = {
            "steps": len(st),
            "step_ms_p50": _pct(st, 0.5),
            "step_ms_p99": _pct(st, 0.99),
            "step_ms_max": max(st) if st else None,
            "server_sim_ms_p50": _pct(sim, 0.5),
            "server_sim_ms_p99": _pct(sim, 0.99),
            "resets": len(rs),
            "reset_ms_p50": _pct(rs, 0.5),
            "reset_ms_p99": _pct(rs, 0.99),
        }
    summary.update(
        {
            "load_s": round(load_s, 2),
            "steps": tally.steps,
            "episodes": tally.episodes,
            "terminated_episodes": tally.terminated,
            "sessions_by_role": tally.roles,
            "sessions_by_case": {case: sum(1 for c, _ in plan(cfg) if c == case) for case in cases},
            "inflight_disconnect_outcomes": tally.inflight_outcome,
            "idle_sessions_found_reaped": tally.idle_checked,
            "latency": latency,
            "bad_requests": tally.bad,
            "bad_requests_total": sum(v["sent"] for v in tally.bad.values()),
            "unexpected_errors": tally.unexpected,
            "load_average_at_end": list(os.getloadavg()),
        }
    )
    summary["ok"] = not tally.unexpected and rss_ok
    write_outputs(cfg, rows, summary)
    return summary


def write_outputs(cfg: SoakConfig, rows, summary: dict) -> None:
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "soak-rss.csv", "w") as f:
        f.write("t_s,rss_kib,sessions,phase,round\n")
        for t, rss, sessions, phase, rnd in rows:
            f.write(f"{t:.3f},{rss},{'' if sessions is None else sessions},{phase},{rnd + 1}\n")
    summary["files"] = {"rss_csv": str(out / "soak-rss.csv"), "summary": str(out / "soak.json")}
    if cfg.plot and rows:
        png = plot_rss(rows, summary, out / "soak-rss.png")
        if png:
            summary["files"]["rss_png"] = str(png)
    (out / "soak.json").write_text(json.dumps(summary, indent=2) + "\n")


def plot_rss(rows, summary: dict, path: Path) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    t = [r[0] for r in rows]
    mib = [r[1] / 1024 for r in rows]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, mib, lw=1, color="C0", label="server VmRSS")
    base = summary["rss_kib"]["baseline_after_warmup"]
    if base:
        ax.axhline(base / 1024, color="C2", ls="--", lw=1, label="baseline (after warm-up)")
        ax.axhline(base * (1 + summary["rss_kib"]["tolerance"]) / 1024, color="C3", ls=":", lw=1, label="goal: end below")
    ax.set_xlabel("time since server start (s)")
    ax.set_ylabel("RSS (MiB)")
    ts = [(r[0], r[2]) for r in rows if r[2] is not None]
    if ts:
        ax2 = ax.twinx()
        ax2.step([x for x, _ in ts], [y for _, y in ts], where="post", color="C1", lw=0.8, alpha=0.7, label="live sessions")
        ax2.set_ylabel("live sessions")
        ax2.legend(loc="upper right", fontsize=8)
    phases, last = [], None
    for r in rows:
        if (r[3], r[4]) != last:
            phases.append((r[0], r[3] if not r[4] else f"{r[3]} {r[4] + 1}"))
            last = (r[3], r[4])
    for x, name in phases[1:]:
        ax.axvline(x, color="0.7", lw=0.6)
        ax.text(x, ax.get_ylim()[0], " " + name, rotation=90, va="bottom", fontsize=7, color="0.4")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("gridsim-server RSS during the soak", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def print_report(s: dict, log=print) -> None:
    r = s["rss_kib"]
    mib = lambda k: f"{k / 1024:.1f} MiB" if k else "?"  # noqa: E731
    log("")
    log(f"sessions {sum(s['sessions_by_case'].values())} ({', '.join(f'{k}: {v}' for k, v in s['sessions_by_case'].items())}); roles {s['sessions_by_role']}")
    log(f"load {s['load_s']} s: {s['steps']} steps, {s['episodes']} episodes ({s['terminated_episodes']} terminated), {s['bad_requests_total']} bad requests")
    log("| case | steps | Step p50 (ms) | Step p99 (ms) | Step max (ms) | server sim p50 / p99 (ms) | Reset p50 / p99 (ms) |")
    log("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    f = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    for case, v in s["latency"].items():
        log(f"| {case} | {v['steps']} | {f(v['step_ms_p50'])} | {f(v['step_ms_p99'])} | {f(v['step_ms_max'])} | {f(v['server_sim_ms_p50'])} / {f(v['server_sim_ms_p99'])} | {f(v['reset_ms_p50'])} / {f(v['reset_ms_p99'])} |")
    log("bad requests (sent / as expected): " + ", ".join(f"{k} {v['sent']}/{v['as_expected']}" for k, v in s["bad_requests"].items()))
    log(f"disconnect with a Step in flight: {s['inflight_disconnect_outcomes']}; idle sessions found reaped by their own client: {s['idle_sessions_found_reaped']}")
    rp = s["reaper"]
    log(f"reaper: {rp['found_gone']} of {rp['left_without_close']} sessions left without CloseSession gone, {rp['server_sessions_after']} live after {rp['waited_s']} s")
    log(f"RSS: start {mib(r['start'])}, baseline after warm-up {mib(r['baseline_after_warmup'])}, peak {mib(r['peak'])} ({r['peak_phase']}, t={r['peak_at_s']} s), at load end {mib(r['at_load_end'])}, end {mib(r['end'])}")
    if len(r["end_by_round"]) > 1:
        log("RSS end after each round: " + ", ".join(mib(k) for k in r["end_by_round"]))
    log(f"RSS end / baseline = {r['end_over_baseline']:.3f} (goal <= {1 + r['tolerance']:.2f}): {'met' if r['goal_met'] else 'NOT MET'}")
    if s["unexpected_errors"]:
        log(f"{len(s['unexpected_errors'])} UNEXPECTED ERRORS:")
        for e in s["unexpected_errors"][:50]:
            log(f"  {e['session']}: {e['what']}: {e['code']}/{e['reason'] or '-'}: {e['detail']}")
        if len(s["unexpected_errors"]) > 50:
            log(f"  ... and {len(s['unexpected_errors']) - 50} more (all in the JSON)")
    else:
        log("unexpected errors: none")
    la0, la1 = s["load_average_at_start"], s["load_average_at_end"]
    log(f"machine: {s['cores']} cores, load average (1 min) {la0[0]:.1f} at the start, {la1[0]:.1f} at the end")
    log(f"files: {', '.join(s['files'].values())}")


def activsg2000_dir() -> Path:
    return Path(os.environ.get("GRIDSIM_ACTIVSG2000_DIR", REPO.parent / "shared" / "cases" / "ACTIVSg2000"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sessions", type=int, default=64, help="concurrent sessions (default 64)")
    p.add_argument("--steps", type=int, default=1000, help="good Steps per full-length session (default 1000)")
    p.add_argument("--big-every", type=int, default=8, help="1 session in this many on ACTIVSg2000 (default 8)")
    p.add_argument("--no-2000", action="store_true", help="the 9-bus case only")
    p.add_argument("--episode-steps", type=int, default=None, help="max_steps of every episode (default: the case's, 50)")
    p.add_argument("--idle-timeout", type=float, default=5.0, help="the server's --session-idle-timeout, s (default 5)")
    p.add_argument("--bad-rate", type=float, default=0.05, help="probability that a Step is replaced by a bad request (default 0.05)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rounds", type=int, default=1, help="load phases one after the other on the same server, each followed by the reaper wait and an end RSS (default 1)")
    p.add_argument("--rss-interval", type=float, default=0.25, help="RSS sampling period, s (default 0.25)")
    p.add_argument("--rss-tolerance", type=float, default=0.10, help="end RSS goal: at most (1 + this) x baseline (default 0.10)")
    p.add_argument("--settle", type=float, default=3.0, help="seconds of settling before the baseline and the end RSS (default 3)")
    p.add_argument("--server", default=None, metavar="PATH", help="gridsim-server binary (default: $GRIDSIM_SERVER_BIN, PATH, target/release, target/debug)")
    p.add_argument("--server-arg", action="append", default=[], help="extra gridsim-server argument (repeatable, e.g. --server-arg=--threads=2)")
    p.add_argument("--out", type=Path, default=OUT, help="output folder (default bench/out)")
    p.add_argument("--no-plot", action="store_true", help="no soak-rss.png")
    a = p.parse_args(argv)

    try:
        binary = Path(a.server) if a.server else find_server_binary()
    except FileNotFoundError as e:
        print(e, file=sys.stderr)
        return 2
    if not binary.is_file():
        print(f"no server binary at {binary}", file=sys.stderr)
        return 2
    big_dir = activsg2000_dir()
    big_case = None
    if a.no_2000:
        print("ACTIVSg2000: skipped (--no-2000)")
    elif not (big_dir / "ACTIVSg2000.RAW").is_file():
        print(f"ACTIVSg2000: SKIPPED, no {big_dir / 'ACTIVSg2000.RAW'} (set $GRIDSIM_ACTIVSG2000_DIR, or --no-2000 to silence this)")
    else:
        big_case = big_dir.name
    cfg = SoakConfig(
        sessions=a.sessions, steps=a.steps, big_case=big_case, big_case_dir=big_dir if big_case else None, big_every=a.big_every, episode_steps=a.episode_steps,
        idle_timeout=a.idle_timeout, bad_rate=a.bad_rate, rounds=max(1, a.rounds), seed=a.seed, rss_interval=a.rss_interval, rss_tolerance=a.rss_tolerance,
        settle_s=a.settle, server_args=a.server_arg, out=a.out, plot=not a.no_plot,
    )
    profile = "release" if "release" in binary.parts else "debug" if "debug" in binary.parts else "unknown"
    print(f"gridsim-server: {binary} ({profile} build{'' if profile == 'release' else ': latencies are those of a debug build'})")
    try:
        summary = soak(binary, cfg)
    except RuntimeError as e:  # the server did not start
        print(e, file=sys.stderr)
        return 2
    summary["profile"] = profile
    (Path(cfg.out) / "soak.json").write_text(json.dumps(summary, indent=2) + "\n")
    print_report(summary)
    return 0 if summary["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
