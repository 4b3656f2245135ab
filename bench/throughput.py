#!/usr/bin/env python3
"""Throughput of gridsim from Python: per-session Step vs StepBatch, one table side by side.

    python bench/throughput.py                       # 9-bus and (if its data is there) ACTIVSg2000
    python bench/throughput.py --train-2000          # + a 100-episode 2000-bus DDPG run, --num-envs 1 vs 2 (long)
    python bench/throughput.py --profile             # + a pyinstrument profile of the 128-env StepBatch loop

It starts target/release/gridsim-server (target/debug/ if there is no release build; it says
which: compare figures of the release build only) with --case-dir for ACTIVSg2000
($GRIDSIM_ACTIVSG2000_DIR, default ../shared/cases/ACTIVSg2000) and measures, from this Python
process:

* 9-bus env-steps/s with 1, 8, 32 and 128 environments, (a) gymnasium's SyncVectorEnv over
  GridSimEnvs: one Step RPC per environment, one after the other; (b) GridSimVectorEnv: one
  StepBatch per step, the server stepping the sessions on its worker threads. Whole episodes
  (reset + 50 steps, the default random load step, Vrefs held at their initial values), repeated
  for at least --min-seconds; the resets are in the time, the count is the 50 x N steps.
* ACTIVSg2000 agent steps/s with 1 and 2 environments (the same two ways; steps only, after the
  reset), and the ratio 2 / 1.
* --train-2000: the wall time of `gridsim-train --case activsg2000 --episodes 100` with --num-envs 1
  and 2 (minutes).

No figure is checked against a goal here (speed is measured, never asserted); the table says
where the issue's goals are. Results also go to bench/out/throughput.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "client-py" / "src"))

import numpy as np  # noqa: E402
from gymnasium.vector import SyncVectorEnv  # noqa: E402

from gridsim_client import GridSimClient, GridSimEnv, GridSimVectorEnv, pb  # noqa: E402
from gridsim_client._server import LocalServer  # noqa: E402

OUT = REPO / "bench" / "out"


def server_binary(given: str | None) -> tuple[Path, str]:
    if given:
        return Path(given), "given"
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "gridsim-server"
        if p.is_file():
            return p, profile
    sys.exit("no target/release/gridsim-server (nor debug): cargo build --release -p gridsim --bin gridsim-server")


def activsg2000_dir() -> Path:
    return Path(os.environ.get("GRIDSIM_ACTIVSG2000_DIR", REPO.parent / "shared" / "cases" / "ACTIVSg2000"))


def hold_actions(env) -> np.ndarray:
    """The [-1, 1] action that holds each generator's initial Vref."""
    span = np.where(env.vref_max > env.vref_min, env.vref_max - env.vref_min, 1.0)
    return (2.0 * (env.initial_vref - env.vref_min) / span - 1.0).astype(np.float32)


def process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of process `pid` so far (all its threads; Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def episodes_per_second(envs, n: int, steps: int, min_s: float, hold: np.ndarray, count_reset: bool = True, server_pid: int | None = None, min_episodes: int = 1) -> tuple[float, int, dict]:
    """env-steps/s over whole episodes (reset + `steps` steps) repeated for min_s seconds and at
    least min_episodes times;
    count_reset=False times the steps only. Also the CPU time per env-step of the server process
    and of this one (the client) over the same interval, in microseconds: unlike the rate, these
    hardly depend on what else the machine runs."""
    actions = np.tile(hold, (n, 1))

    def clocks() -> np.ndarray:
        """Wall time, this process's CPU time, the server's CPU time (s)."""
        return np.array([time.perf_counter(), time.process_time(), process_cpu_s(server_pid) if server_pid else 0.0])

    done_steps, seed, episodes = 0, 0, 0
    spent = np.zeros(3)  # wall, client CPU, server CPU
    while spent[0] < min_s or episodes < max(min_episodes, 1):
        episodes += 1
        start = clocks()
        envs.reset(seed=seed)
        if not count_reset:
            start = clocks()
        for _ in range(steps):
            envs.step(actions)
        spent += clocks() - start
        done_steps += n * steps
        seed += n
    elapsed, client_cpu, server_cpu = spent
    cpu = {"client_cpu_us": 1e6 * client_cpu / done_steps}
    if server_pid:
        cpu["server_cpu_us"] = 1e6 * server_cpu / done_steps
    return done_steps / elapsed, done_steps, cpu


def sync_envs(target: str, case: str, n: int, scenario=None) -> SyncVectorEnv:
    return SyncVectorEnv([lambda: GridSimEnv(target, case, scenario=scenario) for _ in range(n)])


def measure(target: str, case: str, counts: list[int], steps: int, min_s: float, scenario=None, count_reset=True, log=print, server_pid: int | None = None, min_episodes: int = 1) -> list[dict]:
    rows = []
    for n in counts:
        row = {"case": case, "num_envs": n}
        for kind in ("step", "step_batch"):
            envs = sync_envs(target, case, n, scenario) if kind == "step" else GridSimVectorEnv(target, case, n, scenario=scenario)
            try:
                single = envs.envs[0] if kind == "step" else envs
                rate, count, cpu = episodes_per_second(envs, n, steps, min_s, hold_actions(single), count_reset, server_pid, min_episodes)
            finally:
                envs.close()
            row[kind] = rate
            row[kind + "_steps"] = count
            row.update({f"{kind}_{k}": v for k, v in cpu.items()})
            cpu_text = ", ".join(f"{k.removesuffix('_cpu_us')} {v:.0f} us" for k, v in cpu.items())
            log(f"  {case} {kind:>10} x{n:<4} {rate:10.0f} env-steps/s ({count} steps; CPU per env-step: {cpu_text})")
        rows.append(row)
    return rows


def best_row(rows: list[dict]) -> dict:
    """Of several measurements of one row, the one with each kind's best rate (its CPU figures
    with it)."""
    def kind_of(key: str) -> str | None:  # "step_batch_steps" -> "step_batch", "step" -> "step"
        return next((kind for kind in ("step_batch", "step") if key == kind or key.startswith(kind + "_")), None)

    best = dict(rows[0])
    for kind in ("step", "step_batch"):
        top = max(rows, key=lambda r: r[kind])
        best.update({k: v for k, v in top.items() if kind_of(k) == kind})
    return best


def profile_batch(target: str, n: int, steps: int) -> Path | None:
    try:
        from pyinstrument import Profiler
    except ImportError:
        print("--profile needs pyinstrument (pip install pyinstrument; in the `dev` extra)")
        return None
    envs = GridSimVectorEnv(target, "ieee9", n)
    actions = np.tile(hold_actions(envs), (n, 1))
    envs.reset(seed=0)
    prof = Profiler(interval=0.0005)
    prof.start()
    for _ in range(2):
        envs.reset()
        for _ in range(steps):
            envs.step(actions)
    prof.stop()
    envs.close()
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"profile-stepbatch-{n}.txt"
    path.write_text(prof.output_text(unicode=False, color=False, show_all=False))
    return path


def train_2000(target: str, episodes: int, log=print) -> list[dict]:
    rows = []
    for n in (1, 2):
        out = OUT / f"train-activsg2000-{episodes}ep-n{n}"
        cmd = [sys.executable, "-m", "gridsim_client.cli", "train", "--target", target, "--case", "activsg2000", "--episodes", str(episodes), "--num-envs", str(n), "--no-progress", "--out", str(out)]
        log("  " + " ".join(cmd[1:]))
        t = time.perf_counter()
        subprocess.run(cmd, check=True, env={**os.environ, "PYTHONPATH": str(REPO / "client-py" / "src")})
        wall = time.perf_counter() - t
        s = json.loads((out / "train_summary.json").read_text())
        rows.append({"num_envs": n, "wall_s": wall, "time_s": s["time_s"], "final_moving_avg": s["final_moving_avg"]})
        log(f"  --num-envs {n}: {wall:.1f} s (train_summary: total {s['time_s']['total']:.1f} s, simulation {s['time_s']['simulation']:.1f} s, learning {s['time_s']['learning']:.1f} s)")
    return rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", default="1,8,32,128", help="9-bus environment counts (default 1,8,32,128)")
    p.add_argument("--min-seconds", type=float, default=3.0, help="time each 9-bus figure for at least this long (default 3)")
    p.add_argument("--steps-2000", type=int, default=25, help="ACTIVSg2000 steps per episode timed (default 25)")
    p.add_argument("--episodes-2000", type=int, default=4, help="ACTIVSg2000 episodes per figure (default 4)")
    p.add_argument("--rounds-2000", type=int, default=3, help="ACTIVSg2000 rounds of 1 then 2 environments; the table keeps each one's best (default 3)")
    p.add_argument("--no-2000", action="store_true", help="skip ACTIVSg2000")
    p.add_argument("--train-2000", action="store_true", help="also time a 2000-bus DDPG run, --num-envs 1 vs 2 (minutes)")
    p.add_argument("--train-episodes", type=int, default=100, help="episodes of --train-2000 (default 100)")
    p.add_argument("--profile", action="store_true", help="also profile the 128-env StepBatch loop (pyinstrument)")
    p.add_argument("--server", default=None, metavar="PATH", help="this gridsim-server binary instead of target/release (or target/debug)")
    p.add_argument("--server-arg", action="append", default=[], help="extra gridsim-server argument (repeatable, e.g. --server-arg=--threads=2)")
    a = p.parse_args()
    for flag in ("min_seconds", "steps_2000", "episodes_2000", "rounds_2000", "train_episodes"):
        value = getattr(a, flag)
        if not value >= (0 if flag == "min_seconds" else 1):
            p.error(f"--{flag.replace('_', '-')} {value}: must be {'>= 0' if flag == 'min_seconds' else 'at least 1'}")
    try:
        counts = [int(x) for x in a.envs.split(",")]
    except ValueError:
        counts = []
    if not counts or min(counts) < 1:
        p.error(f"--envs {a.envs!r}: expected environment counts >= 1, comma-separated (e.g. 1,8,32,128)")

    binary, profile = server_binary(a.server)
    print(f"gridsim-server: {binary} ({profile} build{'' if profile == 'release' else ': NOT the release build, figures not comparable'})")
    data = activsg2000_dir()
    has_2000 = not a.no_2000 and (data / "ACTIVSg2000.RAW").is_file()
    args = ["--max-sessions", "1024", *a.server_arg]
    if has_2000:
        args += ["--case-dir", str(data.parent)]
    cores = os.cpu_count()
    result: dict = {"server": str(binary), "profile": profile, "cores": cores, "machine": platform.processor() or platform.machine(), "server_args": args}
    with LocalServer(binary, args=args) as srv:
        with GridSimClient(srv.target) as c:
            threads = c._call(c._stub.ListCases, pb.ListCasesRequest(), "ListCases").threads
        result["server_threads"] = threads
        print(f"server at {srv.target}, {cores} cores, {threads or '?'} StepBatch worker threads")
        print("9-bus (reset + 50 steps per episode):")
        pid = srv.proc.pid if Path(f"/proc/{srv.proc.pid}/stat").is_file() else None
        result["ieee9"] = measure(srv.target, "ieee9", counts, 50, a.min_seconds, server_pid=pid)
        if has_2000:
            print(f"ACTIVSg2000 ({a.episodes_2000} episodes of {a.steps_2000} steps per figure, steps only):")
            # Rounds of 1 then 2 environments, the best rate of each kept: the ratio then compares
            # the two at the host's best speed, not a fast moment of one with a slow one of the other
            # (a shared virtual machine's speed drifts by tens of percent within a minute).
            rounds = []
            for r in range(a.rounds_2000):
                print(f" round {r + 1} of {a.rounds_2000}")
                rounds.append(
                    measure(srv.target, "activsg2000", [1, 2], a.steps_2000, 0.0, scenario={"max_steps": a.steps_2000}, count_reset=False, server_pid=pid, min_episodes=a.episodes_2000)
                )
            result["activsg2000_rounds"] = rounds
            result["activsg2000"] = [best_row([rnd[k] for rnd in rounds]) for k in range(2)]
        else:
            print(f"ACTIVSg2000: skipped ({'--no-2000' if a.no_2000 else f'no {data}/ACTIVSg2000.RAW'})")
        if a.profile:
            path = profile_batch(srv.target, 128, 50)
            if path:
                print(f"profile of the 128-env StepBatch loop: {path}")
        if a.train_2000 and has_2000:
            print(f"ACTIVSg2000 DDPG, {a.train_episodes} episodes:")
            result["train_activsg2000"] = train_2000(srv.target, a.train_episodes)

    # The table.
    print()
    print("| case | environments | Step, one at a time (env-steps/s) | StepBatch (env-steps/s) | StepBatch / Step |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for r in result["ieee9"] + result.get("activsg2000", []):
        print(f"| {r['case']} | {r['num_envs']} | {r['step']:,.0f} | {r['step_batch']:,.0f} | {r['step_batch'] / r['step']:.2f}x |")
    if "step_batch_server_cpu_us" in result["ieee9"][0]:
        # What the CPU time says the cores could do: the rate with every core busy, server and
        # client together (what a busy or throttled host does to the measured rate cancels).
        print()
        print("| case | environments | StepBatch CPU per env-step: server (us) | client (us) | env-steps/s on all cores at this CPU cost |")
        print("| --- | ---: | ---: | ---: | ---: |")
        for r in result["ieee9"] + result.get("activsg2000", []):
            total = r["step_batch_server_cpu_us"] + r["step_batch_client_cpu_us"]
            r["step_batch_cpu_bound"] = cores * 1e6 / total
            print(f"| {r['case']} | {r['num_envs']} | {r['step_batch_server_cpu_us']:,.1f} | {r['step_batch_client_cpu_us']:,.1f} | {r['step_batch_cpu_bound']:,.0f} |")
    if "activsg2000" in result:
        one, two = result["activsg2000"]
        print(f"\nACTIVSg2000, 2 environments vs 1 with StepBatch: {two['step_batch'] / one['step_batch']:.2f}x (goal >= 1.8x); 9-bus goal: >= 10,000 env-steps/s with StepBatch on 2 cores")
    for r in result.get("train_activsg2000", []):
        print(f"ACTIVSg2000 DDPG {a.train_episodes} episodes, --num-envs {r['num_envs']}: {r['wall_s']:.1f} s")
    if len(result.get("train_activsg2000", [])) == 2:
        one, two = result["train_activsg2000"]
        print(f"  speed-up {one['wall_s'] / two['wall_s']:.2f}x")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "throughput.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"\n{profile} build, {cores} cores; details in {OUT / 'throughput.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
