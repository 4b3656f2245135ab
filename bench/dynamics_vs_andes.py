#!/usr/bin/env python3
"""Dynamic-simulation benchmark: gridsim against ANDES 2.0.0.

Scenarios (all at a fixed step, default dt = 1/120 s):

* ``ieee9_step``: IEEE 9-bus (``cases/ieee9/ieee9.raw`` + ``.dyr``), the study's
  55 s episode: +90 Mvar reactive load at bus 5 at t = 5 s.
* ``ieee9_flat``: the same case, 10 s, no event.
* ``activsg2000_flat``: Texas 2000-bus (``$GRIDSIM_ACTIVSG2000_DIR`` or
  ``<repo>/../shared/cases/ACTIVSg2000``), 10 s, no event.  ANDES is expected
  not to initialise this one; its error is caught and recorded.
* ``activsg2000_reduced_flat``: the same RAW with a DYR variant ANDES 2.0.0 can
  run (``bench/activsg2000_andes_variant.py``, written to ``bench/out/``):
  ESDC1A -> IEEET1 (ANDES's ESDC1A fails in TDS.init) and, in the default
  ``matched`` mode, ANDES's own silent substitutions written out explicitly
  (GGOV1 -> TGOV1, ESAC6A/EXPIC1/SCRX -> SEXS, GENSAL -> GENROU) so both tools
  run the same models from the same files.  10 s, no event; flatness
  (max |V(t) - V(0)|) is checked in both tools.
* ``activsg2000_reduced_step`` (opt-in, ``--activsg-step``): the same variant,
  55 s, +230 Mvar reactive load at bus 7069 at t = 5 s.

gridsim runs as ``target/release/gridsim simulate ...``; its own reported wall
time (last stderr line, ``simulated ... s in N steps, W s wall``) and the process
wall time are both recorded.

ANDES runs in a subprocess (this file, ``--andes-worker``) under
``<repo>/.venv-andes/bin/python``, like ``bench/powerflow_vs_andes.py``:
``andes.load(raw, addfile=dyr, setup=False)``, an ``Alter`` device for the
load step, ``setup()``, ``PFlow.run()``, then ``TDS.run()`` with
``TDS.config.fixt=1, shrinkt=0, tstep=dt, tf=T``.  Only ``TDS.run()`` is timed
as ANDES's simulation time (``TDS.init`` is timed separately).

Load representation.  ANDES's ``PQ`` turns loads into constant impedance in
TDS by default (``p2z = q2z = 1``), so gridsim runs with ``--load-model z,z``
by default.  gridsim's ``change_load`` on a z-type component adds
``dq / V^2`` to the bus's load susceptance, V being the bus voltage at the
event; ANDES gets the same step as ``Alter(model=PQ, dev=<load at bus 5>,
src=Xeq, method='+', amount=dq / V5^2)`` at t = 5 s, with V5 taken from the
ANDES power flow (the pre-event steady state of a flat run).

Results: a summary on stdout and ``bench/out/dynamics_vs_andes.json``.
The driver itself needs only the standard library.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import activsg2000_andes_variant as activsg_variant  # noqa: E402  (bench/, standard library only)

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_VENV = REPO_ROOT / ".venv-andes"
DEFAULT_OUT = REPO_ROOT / "bench" / "out" / "dynamics_vs_andes.json"
DEFAULT_GRIDSIM = REPO_ROOT / "target" / "release" / "gridsim"
DEFAULT_ACTIVSG_DIR = REPO_ROOT.parent / "shared" / "cases" / "ACTIVSg2000"
IEEE9_RAW = REPO_ROOT / "cases" / "ieee9" / "ieee9.raw"
IEEE9_DYR = REPO_ROOT / "cases" / "ieee9" / "ieee9.dyr"
OPENBLAS_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
GRIDSIM_WALL_RE = re.compile(
    r"simulated\s+([0-9.eE+-]+)\s+s\s+in\s+(\d+)\s+steps,\s+([0-9.eE+-]+)\s+s\s+wall")


# --------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------

def dyr_model_names(dyr_path: Path) -> dict[str, int]:
    """Count the quoted model names (second field) of a PSS/E DYR file's records."""
    counts: dict[str, int] = {}
    text = Path(dyr_path).read_text(encoding="latin-1")
    for record in text.split("/"):
        match = re.search(r"'([^']+)'", record)
        if match:
            name = match.group(1).strip().upper()
            counts[name] = counts.get(name, 0) + 1
    return counts


def ratio(a: float | None, b: float | None) -> float | None:
    """a / b, or None when either is missing or b is zero."""
    if a is None or b is None or b == 0:
        return None
    return a / b


def fmt(value, spec: str = ".4f") -> str:
    """Format a number, or '-' for None."""
    return "-" if value is None else format(value, spec)


# --------------------------------------------------------------------------
# ANDES (runs inside the ANDES venv as a subprocess)
# --------------------------------------------------------------------------

def andes_dyr_mapping(andes_module, dyr_counts: dict[str, int]) -> dict:
    """Which ANDES model each DYR model is converted to, from ANDES's psse-dyr.yaml."""
    import yaml

    path = Path(andes_module.__file__).parent / "io" / "psse-dyr.yaml"
    with open(path) as handle:
        table = yaml.safe_load(handle)
    mapping = {}
    for name, count in sorted(dyr_counts.items()):
        entry = table.get(name)
        if entry is None:
            mapping[name] = {"count": count, "andes_model": None, "note": "not in psse-dyr.yaml"}
        else:
            mapping[name] = {"count": count, "andes_model": entry.get("destination", name)}
    return {"yaml": str(path), "models": mapping}


def failing_andes_model(exc: BaseException) -> str | None:
    """The class name of the innermost ANDES model whose method raised ``exc``, if any."""
    name = None
    tb = exc.__traceback__
    while tb is not None:
        owner = tb.tb_frame.f_locals.get("self")
        if owner is not None and hasattr(owner, "class_name") and hasattr(owner, "n"):
            name = f"{owner.class_name} (n={owner.n})"
        tb = tb.tb_next
    return name


def andes_worker(args: argparse.Namespace) -> None:
    """Entry point of the ``--andes-worker`` subprocess; writes JSON to ``--worker-out``."""
    import logging

    result: dict = {"stage": "import"}
    try:
        t0 = time.perf_counter()
        import andes
        import numpy as np
        result["import_s"] = time.perf_counter() - t0
        result["andes_version"] = andes.__version__
        result["numpy_version"] = np.__version__
        result["python_version"] = platform.python_version()
        andes.config_logger(stream_level=logging.WARNING, file=False)
        result["dyr_mapping"] = andes_dyr_mapping(andes, dyr_model_names(Path(args.dyr)))

        result["stage"] = "load"
        t0 = time.perf_counter()
        ss = andes.load(args.raw, addfile=args.dyr, setup=False, no_output=True,
                        default_config=True, config_option=args.config_option or None)
        result["config_option"] = list(args.config_option)
        if ss is None:
            raise RuntimeError("andes.load returned None (parse failure)")
        step = None
        if args.step_dq_mvar or args.step_dp_mw:
            loads = [idx for idx, bus in zip(ss.PQ.idx.v, ss.PQ.bus.v)
                     if int(bus) == args.step_bus]
            if not loads:
                raise RuntimeError(f"no PQ load at bus {args.step_bus} for the load step")
            step = {"pq_idx": loads[0], "alter_idx": []}
            # Amounts are placeholders, set once the power flow gives V at the bus.
            for src, delta in (("Req", args.step_dp_mw), ("Xeq", args.step_dq_mvar)):
                if delta:
                    idx = f"step_{src}"
                    ss.add("Alter", {"idx": idx, "t": args.step_time, "model": "PQ",
                                     "dev": loads[0], "src": src, "attr": "v",
                                     "method": "+", "amount": 0.0})
                    step["alter_idx"].append((idx, src, delta))
        ss.setup()
        result["load_s"] = time.perf_counter() - t0
        result["devices"] = {name: int(m.n) for name, m in ss.models.items() if m.n > 0}

        result["stage"] = "pflow"
        t0 = time.perf_counter()
        converged = bool(ss.PFlow.run())
        result["pflow_s"] = time.perf_counter() - t0
        result["pflow_converged"] = converged
        result["pflow_iterations"] = int(ss.PFlow.niter)
        if not converged:
            raise RuntimeError("ANDES power flow did not converge")
        mva = float(ss.config.mva)
        if step is not None:
            bus_pos = list(ss.Bus.idx.v).index(args.step_bus)
            v_bus = float(ss.Bus.v.v[bus_pos])
            step["v_bus_pf"] = v_bus
            step["amounts_pu"] = {}
            for idx, src, delta in step["alter_idx"]:
                amount = delta / mva / v_bus ** 2
                ss.Alter.set(src="amount", idx=idx, attr="v", value=amount)
                step["amounts_pu"][src] = amount
            result["load_step"] = step

        result["stage"] = "tds_init"
        tds = ss.TDS
        tds.config.tf = args.t_end
        tds.config.fixt = 1
        tds.config.shrinkt = 0
        tds.config.tstep = args.dt
        tds.config.no_tqdm = 1
        t0 = time.perf_counter()
        tds.init()
        result["tds_init_s"] = time.perf_counter() - t0
        result["tds_initialized"] = bool(tds.initialized)
        if not tds.initialized:
            raise RuntimeError("TDS.init() failed (initialisation check did not pass)")
        result["tds_config"] = {key: getattr(tds.config, key) for key in
                                ("tf", "fixt", "shrinkt", "tstep", "honest", "method",
                                 "tol", "max_iter", "criteria")
                                if hasattr(tds.config, key)}
        result["pq_config"] = {key: getattr(ss.PQ.config, key) for key in
                               ("p2p", "p2i", "p2z", "q2q", "q2i", "q2z", "pq2z")}

        result["stage"] = "tds_run"
        t0 = time.perf_counter()
        ok = tds.run()
        result["tds_run_s"] = time.perf_counter() - t0
        result["tds_ok"] = bool(ok) if ok is not None else None
        result["t_final"] = float(ss.dae.t)
        result["tds_exec_time"] = float(getattr(tds, "exec_time", float("nan")))
        if result["t_final"] < args.t_end - 0.5 * args.dt:
            result["tds_stopped_early"] = True
        buses = list(ss.Bus.idx.v)
        result["final_vm"] = {str(b): float(ss.Bus.v.v[buses.index(b)])
                              for b in args.report_bus if b in buses}
        try:
            ts_t = np.asarray(ss.dae.ts.t)
            result["n_steps_stored"] = int(len(ts_t))
            result["vm_min"] = {}
            result["vm_maxdev"] = {}
            ys = np.asarray(ss.dae.ts.y)
            for b in args.report_bus:
                if b in buses:
                    col = ys[:, ss.Bus.v.a[buses.index(b)]]
                    result["vm_min"][str(b)] = float(col.min())
                    result["vm_maxdev"][str(b)] = float(np.abs(col - col[0]).max())
            # over all buses: the largest |V(t) - V(0)| and |theta(t) - theta(0)| (rad)
            vall = ys[:, np.asarray(ss.Bus.v.a)]
            dev = np.abs(vall - vall[0]).max(axis=0)
            worst = int(dev.argmax())
            result["vm_maxdev_all"] = {"value": float(dev[worst]), "bus": str(buses[worst])}
            aall = ys[:, np.asarray(ss.Bus.a.a)]
            result["va_maxdev_all_rad"] = float(np.abs(aall - aall[0]).max())
        except Exception as exc:  # trajectory stats are a nicety only
            result["ts_note"] = repr(exc)
        result["stage"] = "done"
    except Exception as exc:
        result["error"] = f"{type(exc).__name__}: {exc}"
        result["traceback"] = traceback.format_exc(limit=6)
        result["failing_model"] = failing_andes_model(exc)
    with open(args.worker_out, "w") as handle:
        json.dump(result, handle, default=str)


def run_andes(args: argparse.Namespace, scenario: dict) -> dict:
    """Run one scenario in the ANDES worker subprocess; return its JSON (or an error)."""
    python = Path(args.andes_venv) / "bin" / "python"
    if not python.exists():
        return {"error": f"ANDES unavailable: {python} missing (run bench/setup_andes.sh)"}
    env = dict(os.environ)
    for name in OPENBLAS_VARS:
        env.pop(name, None)
    with tempfile.TemporaryDirectory() as tmp:
        out_path = Path(tmp) / "andes.json"
        cmd = [str(python), str(Path(__file__).resolve()), "--andes-worker",
               "--raw", str(scenario["raw"]), "--dyr", str(scenario["dyr"]),
               "--t-end", repr(scenario["t_end"]), "--dt", repr(args.dt),
               "--worker-out", str(out_path)]
        event = scenario.get("event")
        if event:
            cmd += ["--step-bus", str(event["bus"]), "--step-time", repr(event["time"]),
                    "--step-dq-mvar", repr(event["dq_mvar"]), "--step-dp-mw", repr(event["dp_mw"])]
        for bus in scenario["report_bus"]:
            cmd += ["--report-bus", str(bus)]
        for option in scenario.get("andes_config_option", []):
            cmd += [f"--config-option={option}"]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, env=env, cwd=tmp, timeout=args.timeout,
                                  capture_output=True, text=True)
        except subprocess.TimeoutExpired:
            return {"error": f"ANDES worker timed out after {args.timeout:.0f} s"}
        wall = time.perf_counter() - t0
        if not out_path.exists():
            return {"error": f"ANDES worker failed (exit {proc.returncode})",
                    "stderr_tail": proc.stderr[-3000:]}
        with open(out_path) as handle:
            out = json.load(handle)
        out["process_wall_s"] = wall
        out["log_tail"] = (proc.stdout + proc.stderr)[-3000:]
        return out


# --------------------------------------------------------------------------
# gridsim
# --------------------------------------------------------------------------

def ensure_gridsim(binary: Path, allow_build: bool) -> tuple[Path | None, str | None]:
    """Return the gridsim binary, building it with cargo if missing."""
    if binary.exists():
        return binary, None
    if not allow_build:
        return None, f"gridsim unavailable: {binary} missing (build disabled)"
    cargo = shutil.which("cargo")
    if cargo is None:
        return None, f"gridsim unavailable: {binary} missing and cargo not found"
    print(f"[gridsim] {binary} missing: cargo build --release -p gridsim --bin gridsim", flush=True)
    proc = subprocess.run([cargo, "build", "--release", "-p", "gridsim", "--bin", "gridsim"],
                          cwd=REPO_ROOT)
    if proc.returncode != 0 or not binary.exists():
        return None, f"cargo build failed (exit {proc.returncode})"
    return binary, None


def write_events_toml(path: Path, event: dict) -> None:
    """Write the gridsim events file for one ``change_load`` event."""
    path.write_text(
        "[[event]]\n"
        f"time = {event['time']!r}\n"
        'kind = "change_load"\n'
        f"bus = {event['bus']}\n"
        f"delta_p_mw = {event['dp_mw']!r}\n"
        f"delta_q_mvar = {event['dq_mvar']!r}\n")


def read_last_row(csv_path: Path) -> dict[str, float]:
    """The last row of gridsim's channel CSV as {column: value}, plus column minima."""
    with open(csv_path, newline="") as handle:
        rows = list(csv.reader(handle))
    header, data = rows[0], [r for r in rows[1:] if r]
    last = {name: float(v) for name, v in zip(header, data[-1])}
    minima = {name: min(float(r[i]) for r in data) for i, name in enumerate(header)}
    first = [float(v) for v in data[0]]
    maxdev = {name: max(abs(float(r[i]) - first[i]) for r in data)
              for i, name in enumerate(header)}
    return {"last": last, "min": minima, "maxdev": maxdev, "n_rows": len(data)}


def run_gridsim(args: argparse.Namespace, binary: Path, scenario: dict) -> dict:
    """Run ``gridsim simulate`` for one scenario; return timings and final voltages.

    If the run fails because of DYR models gridsim does not know, it is retried
    once with ``--skip-unknown-models`` (recorded in the result).
    """
    with tempfile.TemporaryDirectory() as tmp:
        out_csv = Path(tmp) / "out.csv"
        cmd = [str(binary), "simulate", "--raw", str(scenario["raw"]),
               "--dyr", str(scenario["dyr"]), "--t-end", repr(scenario["t_end"]),
               "--dt", repr(args.dt), "--load-model", args.load_model, "--out", str(out_csv)]
        for bus in scenario["report_bus"]:
            cmd += ["--channel", f"vm:{bus}"]
        if scenario.get("event"):
            events = Path(tmp) / "events.toml"
            write_events_toml(events, scenario["event"])
            cmd += ["--events", str(events)]
        result: dict = {}
        for attempt in range(2):
            t0 = time.perf_counter()
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
            except subprocess.TimeoutExpired:
                return {"error": f"gridsim timed out after {args.timeout:.0f} s", "command": cmd}
            wall = time.perf_counter() - t0
            result = {"command": cmd, "process_wall_s": wall, "exit_code": proc.returncode,
                      "stderr_tail": proc.stderr[-3000:]}
            if proc.returncode == 0:
                break
            if attempt == 0 and "--skip-unknown-models" not in cmd:
                cmd = cmd + ["--skip-unknown-models"]
                continue
        if proc.returncode != 0:
            result["error"] = f"gridsim exited {proc.returncode}: {proc.stderr.strip()[-500:]}"
            return result
        match = GRIDSIM_WALL_RE.search(proc.stderr)
        if match:
            result["simulated_s"] = float(match.group(1))
            result["steps"] = int(match.group(2))
            result["reported_wall_s"] = float(match.group(3))
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        result["summary_line"] = lines[-1] if lines else None
        table = read_last_row(out_csv)
        result["t_final"] = table["last"].get("time")
        result["final_vm"] = {str(b): table["last"].get(f"vm:{b}") for b in scenario["report_bus"]}
        result["vm_min"] = {str(b): table["min"].get(f"vm:{b}") for b in scenario["report_bus"]}
        result["vm_maxdev"] = {str(b): table["maxdev"].get(f"vm:{b}")
                               for b in scenario["report_bus"]}
        result["init_warnings"] = [line.strip() for line in proc.stderr.splitlines()
                                   if "initial condition suspect" in line]
        result["n_rows"] = table["n_rows"]
        return result


# --------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------

def scenarios(args: argparse.Namespace) -> list[dict]:
    """The scenarios to run, as dicts of raw, dyr, t_end, event, report buses."""
    step = {"time": 5.0, "bus": 5, "dp_mw": 0.0, "dq_mvar": 90.0}
    out = [
        {"name": "ieee9_step", "raw": IEEE9_RAW, "dyr": IEEE9_DYR, "t_end": args.t_end_step,
         "event": step, "report_bus": [5, 8],
         "description": f"IEEE 9-bus, +90 Mvar load at bus 5 at t=5 s, {args.t_end_step:g} s"},
        {"name": "ieee9_flat", "raw": IEEE9_RAW, "dyr": IEEE9_DYR, "t_end": args.t_end_flat,
         "event": None, "report_bus": [5, 8],
         "description": f"IEEE 9-bus, no event, {args.t_end_flat:g} s"},
    ]
    if not args.skip_activsg:
        case_dir = Path(args.activsg_dir)
        raw, dyr = case_dir / "ACTIVSg2000.RAW", case_dir / "ACTIVSg2000.dyr"
        out.append({"name": "activsg2000_flat", "raw": raw, "dyr": dyr,
                    "t_end": args.t_end_flat, "event": None, "report_bus": [1001, 7098],
                    "description": f"ACTIVSg2000, no event, {args.t_end_flat:g} s",
                    "missing": not (raw.exists() and dyr.exists())})
        variant = None
        andes_python = Path(args.andes_venv) / "bin" / "python"
        andes_opts = list(args.andes_activsg_option)
        if raw.exists() and dyr.exists():
            if andes_python.exists() and not args.no_probe:
                variant = activsg_variant.build_andes_variant(
                    raw, dyr, andes_python, Path(args.variant_dir), args.activsg_variant,
                    andes_opts, log=lambda m: print(m, flush=True))
            else:
                variant = activsg_variant.write_variant(dyr, Path(args.variant_dir),
                                                        args.activsg_variant)
                variant["note"] = ("written without the ANDES probe (ANDES venv missing or "
                                   "--no-probe): ANDES may not initialise it")
            print("[activsg2000] " + activsg_variant.describe(variant), flush=True)
        vdyr = Path(variant["path"]) if variant else dyr
        report = [7068, 7069, 7099, 7310, 1001]
        out.append({"name": "activsg2000_reduced_flat", "raw": raw, "dyr": vdyr,
                    "t_end": args.t_end_flat, "event": None, "report_bus": report,
                    "variant": variant, "flat_check": True,
                    "andes_config_option": andes_opts,
                    "description": f"ACTIVSg2000, DYR variant '{args.activsg_variant}'"
                                   + (" (ANDES-probed)" if variant and "probe_rounds" in variant
                                      else " (not probed)")
                                   + f", no event, {args.t_end_flat:g} s",
                    "missing": variant is None})
        if args.activsg_step:
            out.append({"name": "activsg2000_reduced_step", "raw": raw, "dyr": vdyr,
                        "t_end": args.t_end_step,
                        "event": {"time": 5.0, "bus": 7069, "dp_mw": 0.0, "dq_mvar": 230.0},
                        "report_bus": report, "variant": variant,
                        "andes_config_option": andes_opts,
                        "description": f"ACTIVSg2000, DYR variant '{args.activsg_variant}', "
                                       f"+230 Mvar load at bus 7069 at t=5 s, "
                                       f"{args.t_end_step:g} s",
                        "missing": variant is None})
    if args.only:
        unknown = set(args.only) - {s["name"] for s in out}
        if unknown:
            raise SystemExit(f"--only: unknown scenario(s) {sorted(unknown)}")
        out = [s for s in out if s["name"] in args.only]
    return out


def print_scenario(entry: dict) -> None:
    """Print one scenario's comparison."""
    gs, an = entry["gridsim"], entry["andes"]
    print(f"\n== {entry['name']}: {entry['description']}")
    if "error" in gs:
        print(f"  gridsim: ERROR {gs['error']}")
    else:
        print(f"  gridsim: reported wall {fmt(gs.get('reported_wall_s'))} s, process wall "
              f"{fmt(gs['process_wall_s'])} s, {gs.get('steps')} steps, t_end {gs.get('t_final')}")
        if "--skip-unknown-models" in gs["command"]:
            print("           (ran with --skip-unknown-models)")
    if "error" in an:
        where = f" in model {an['failing_model']}" if an.get("failing_model") else ""
        print(f"  ANDES:   ERROR at stage '{an.get('stage')}'{where}: {an['error']}")
    else:
        print(f"  ANDES:   TDS.run {fmt(an['tds_run_s'])} s (TDS.init {fmt(an['tds_init_s'])} s, "
              f"load {fmt(an['load_s'])} s, PFlow {fmt(an['pflow_s'])} s), t_end {an['t_final']:.4f}")
        if an.get("tds_stopped_early"):
            print(f"  ANDES:   WARNING: TDS.run stopped at t = {an['t_final']:.4f} s before "
                  f"t_end = {entry['t_end']:g} s (see log_tail in the JSON)")
    cmp_ = entry.get("comparison", {})
    if cmp_.get("andes_over_gridsim_reported") is not None:
        print(f"  ratio ANDES TDS.run / gridsim: {cmp_['andes_over_gridsim_reported']:.1f}x "
              f"(reported wall), {cmp_['andes_over_gridsim_process']:.1f}x (process wall)")
    for bus in entry["report_bus"]:
        g = gs.get("final_vm", {}).get(str(bus))
        a = an.get("final_vm", {}).get(str(bus))
        gmin = gs.get("vm_min", {}).get(str(bus))
        amin = an.get("vm_min", {}).get(str(bus))
        diff = None if g is None or a is None else g - a
        print(f"  V{bus} final: gridsim {fmt(g, '.5f')}  ANDES {fmt(a, '.5f')}  diff {fmt(diff, '+.5f')}"
              f"   min: gridsim {fmt(gmin, '.5f')}  ANDES {fmt(amin, '.5f')}")
    if entry.get("flat_check"):
        for bus in entry["report_bus"]:
            g = gs.get("vm_maxdev", {}).get(str(bus))
            a = an.get("vm_maxdev", {}).get(str(bus))
            print(f"  flat V{bus}: max|V(t)-V(0)| gridsim {fmt(g, '.2e')}  ANDES {fmt(a, '.2e')}")
        if "vm_maxdev_all" in an:
            w = an["vm_maxdev_all"]
            print(f"  flat, ANDES all buses: max|V(t)-V(0)| {w['value']:.2e} (bus {w['bus']}), "
                  f"max|theta(t)-theta(0)| {an['va_maxdev_all_rad']:.2e} rad")
    if gs.get("init_warnings"):
        print(f"  gridsim initial-condition warnings: {len(gs['init_warnings'])} "
              f"(e.g. {gs['init_warnings'][0]})")


def main_benchmark(args: argparse.Namespace) -> int:
    """Run every scenario in both tools, print a summary, write the JSON."""
    binary, gs_error = ensure_gridsim(Path(args.gridsim_bin), not args.no_build)
    results = []
    mapping = None
    for scenario in scenarios(args):
        entry = {k: (str(v) if isinstance(v, Path) else v) for k, v in scenario.items()}
        if scenario.get("missing"):
            entry["gridsim"] = entry["andes"] = {"error": f"case files missing: {scenario['raw']}"}
            results.append(entry)
            print_scenario(entry)
            continue
        print(f"[{scenario['name']}] gridsim ...", flush=True)
        entry["gridsim"] = ({"error": gs_error} if binary is None
                            else run_gridsim(args, binary, scenario))
        if args.skip_andes:
            entry["andes"] = {"error": "skipped (--skip-andes)"}
        else:
            print(f"[{scenario['name']}] ANDES ...", flush=True)
            entry["andes"] = run_andes(args, scenario)
        gs, an = entry["gridsim"], entry["andes"]
        entry["comparison"] = {
            "andes_over_gridsim_reported": ratio(an.get("tds_run_s"), gs.get("reported_wall_s")),
            "andes_over_gridsim_process": ratio(an.get("tds_run_s"), gs.get("process_wall_s")),
        }
        if scenario["name"] == "ieee9_step" and "dyr_mapping" in an:
            mapping = an["dyr_mapping"]
        results.append(entry)
        print_scenario(entry)

    if mapping:
        print("\nANDES model mapping for the IEEE 9-bus DYR (from "
              f"{Path(mapping['yaml']).name}):")
        for name, info in mapping["models"].items():
            print(f"  {name} x{info['count']} -> {info['andes_model']}")
    activsg = next((r for r in results if r["name"] == "activsg2000_flat"), None)
    if activsg and "dyr_mapping" in activsg.get("andes", {}):
        unknown = [n for n, i in activsg["andes"]["dyr_mapping"]["models"].items()
                   if i["andes_model"] is None]
        print(f"ACTIVSg2000 DYR models ANDES has no converter for: {unknown or 'none'}")
        converted = {n: i["andes_model"] for n, i in activsg["andes"]["dyr_mapping"]["models"].items()
                     if i["andes_model"] not in (None, n)}
        print(f"ACTIVSg2000 DYR models ANDES substitutes: {converted}")
        if "devices" in activsg["andes"]:
            print(f"ACTIVSg2000 devices ANDES built: {activsg['andes']['devices']}")

    reduced = next((r for r in results if r["name"] == "activsg2000_reduced_flat"), None)
    if reduced and reduced.get("variant"):
        v = reduced["variant"]
        print(f"\nACTIVSg2000 DYR variant '{v['mode']}' ({v['path']}): records mapped "
              + ", ".join(f"{k} x{n}" for k, n in v["mapped"].items())
              + f"; dropped: {v['dropped'] or 'none'}")
        for note in v["notes"]:
            print(f"  note: {note}")
        if "devices" in reduced.get("andes", {}):
            print(f"ACTIVSg2000 variant, devices ANDES built: {reduced['andes']['devices']}")

    out = {
        "dt": args.dt,
        "load_model_gridsim": args.load_model,
        "host": {"machine": platform.machine(), "python": platform.python_version(),
                 "cpu_count": os.cpu_count()},
        "scenarios": results,
    }
    out_path = Path(args.out)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    with open(out_path, "w") as handle:
        json.dump(out, handle, indent=2, default=str)
    print(f"\nwrote {out_path}")
    return 0


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line options (the worker options are hidden)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dt", type=float, default=1.0 / 120.0, help="fixed step, s (default 1/120)")
    parser.add_argument("--t-end-step", type=float, default=55.0,
                        help="length of the IEEE 9-bus load-step run, s (default %(default)s)")
    parser.add_argument("--t-end-flat", type=float, default=10.0,
                        help="length of the flat runs, s (default %(default)s)")
    parser.add_argument("--load-model", default="z,z",
                        help="gridsim --load-model (default %(default)s, matching ANDES's "
                             "TDS default p2z=q2z=1)")
    parser.add_argument("--activsg-dir", default=os.environ.get("GRIDSIM_ACTIVSG2000_DIR",
                                                                str(DEFAULT_ACTIVSG_DIR)),
                        help="ACTIVSg2000 case directory (default $GRIDSIM_ACTIVSG2000_DIR "
                             "or ../shared/cases/ACTIVSg2000)")
    parser.add_argument("--skip-activsg", action="store_true", help="IEEE 9-bus only")
    parser.add_argument("--activsg-variant", choices=("matched", "minimal"), default="matched",
                        help="DYR variant for the activsg2000_reduced_* scenarios: 'matched' "
                             "(default) writes ANDES's own model substitutions into the file so "
                             "both tools run the same models; 'minimal' replaces ESDC1A only")
    parser.add_argument("--variant-dir", default=str(activsg_variant.DEFAULT_OUT_DIR),
                        help="where the DYR variant is written (default %(default)s)")
    parser.add_argument("--andes-activsg-option", action="append", default=None,
                        metavar="OPT",
                        help="ANDES config_option for the activsg2000_reduced_* runs and the "
                             "variant probe (default PV.pv2pq=1: Q limits in ANDES's power flow; "
                             "without them 199 generators end beyond their Q limits and 18 "
                             "machines get a negative field voltage)")
    parser.add_argument("--no-probe", action="store_true",
                        help="write the DYR variant without probing ANDES for records it "
                             "cannot initialise")
    parser.add_argument("--activsg-step", action="store_true",
                        help="also run activsg2000_reduced_step (55 s, +230 Mvar at bus 7069 "
                             "at 5 s; ANDES needs minutes)")
    parser.add_argument("--only", action="append", default=[], metavar="SCENARIO",
                        help="run only this scenario (repeatable), e.g. "
                             "--only activsg2000_reduced_flat")
    parser.add_argument("--skip-andes", action="store_true", help="do not run ANDES")
    parser.add_argument("--andes-venv", default=str(DEFAULT_VENV),
                        help="ANDES venv (default %(default)s)")
    parser.add_argument("--gridsim-bin", default=str(DEFAULT_GRIDSIM))
    parser.add_argument("--no-build", action="store_true", help="never run cargo")
    parser.add_argument("--timeout", type=float, default=900.0,
                        help="per-run timeout for each tool, s (default %(default)s)")
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="JSON output (default %(default)s)")
    # worker-only options
    parser.add_argument("--andes-worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--worker-out", help=argparse.SUPPRESS)
    parser.add_argument("--raw", help=argparse.SUPPRESS)
    parser.add_argument("--dyr", help=argparse.SUPPRESS)
    parser.add_argument("--t-end", type=float, default=10.0, help=argparse.SUPPRESS)
    parser.add_argument("--step-bus", type=int, default=5, help=argparse.SUPPRESS)
    parser.add_argument("--step-time", type=float, default=5.0, help=argparse.SUPPRESS)
    parser.add_argument("--step-dq-mvar", type=float, default=0.0, help=argparse.SUPPRESS)
    parser.add_argument("--step-dp-mw", type=float, default=0.0, help=argparse.SUPPRESS)
    parser.add_argument("--report-bus", type=int, action="append", default=[], help=argparse.SUPPRESS)
    parser.add_argument("--config-option", action="append", default=[], help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.andes_activsg_option is None:
        args.andes_activsg_option = ["PV.pv2pq=1"]
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.andes_worker:
        andes_worker(args)
        return 0
    return main_benchmark(args)


if __name__ == "__main__":
    sys.exit(main())
