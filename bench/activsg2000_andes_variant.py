#!/usr/bin/env python3
"""Write a variant of the ACTIVSg2000 DYR that ANDES 2.0.0 can initialise and run.

Why.  On the full ``ACTIVSg2000.dyr``, ANDES 2.0.0 fails in ``TDS.init()`` inside
``ESDC1A`` (``IndexError: boolean index did not match indexed array along axis 0;
size of axis is 1 but size of corresponding boolean axis is 12``).  The cause is a
bug in ANDES's ``ESDC1AModel`` (``andes/models/exciter/esdc1a.py``): it derives
from ``ESDC2AModel``, pops the ``VRU``/``VRL`` services and re-creates them as
``ConstService``s, but the anti-windup lag ``LA`` built by ``ESDC2AModel`` still
holds the *old* ``VRU``/``VRL`` objects.  Those are no longer registered, so they
are never allocated (their value stays a length-1 array) and the limiter's
initial check ``do_adjust_upper`` indexes that length-1 array with a length-n
mask.  Any case with an ESDC1A whose initial ``LL_y`` exceeds the (never set)
limit of 0, i.e. every ESDC1A, fails.  ESDC2A (same data, limits scaled by the
terminal voltage) is not affected.

What the variant changes (the record's bus, machine ID and every other record
are kept verbatim; nothing is dropped):

* ``ESDC1A -> IEEET1`` (always).  All 12 ESDC1A records of ACTIVSg2000 have
  TB = TC = 0, i.e. no lead-lag, so ESDC1A reduces exactly to the IEEE type DC1
  structure IEEET1 has; the CONs are TR KA TA [TB TC dropped] VRMAX VRMIN KE TE
  KF TF1 SWITCH E1 SE1 E2 SE2.  A record with TB != TC would not be equivalent
  and is reported (``inexact``).
* With ``mode="matched"`` (the default) also the substitutions ANDES's own DYR
  converter (``andes/io/psse-dyr.yaml``) makes silently are written out
  explicitly, with the parameter values ANDES itself would use, so that gridsim
  runs the *same* models ANDES runs:

  - ``GGOV1 -> TGOV1``: R from GGOV1; T1, VMAX, VMIN, T2, T3, Dt = ANDES's TGOV1
    defaults 0.1, 1.2, 0.0, 0.2, 10.0, 0.0 (ANDES copies only R).
  - ``ESAC6A, EXPIC1 -> SEXS``: ANDES's SEXS defaults TA/TB = 0.4, TB = 5,
    K = 20, TE = 1, EMIN = -99, EMAX = 99 (ANDES copies no parameter).
  - ``SCRX -> SEXS``: ANDES uses the SEXS defaults too; here SCRX's own
    TA/TB, TB, K, TE, EMIN, EMAX are kept instead (SCRX is SEXS plus the
    bus-fed/negative-current options), so the data stays the case's own.
  - ``GENSAL -> GENROU``: ANDES's conversion, X'q = X'd and T'qo = T'do
    (GENROU CONs T'do T''do T'qo T''qo H D Xd Xq X'd X'q X''d Xl S(1.0) S(1.2)).

  With ``mode="minimal"`` only ESDC1A is replaced; ANDES then still makes the
  substitutions above internally, and gridsim runs the case's real GGOV1,
  ESAC6A, EXPIC1, SCRX and GENSAL (so the two tools simulate different models
  for about 465 devices).

* Records ANDES cannot initialise (``build_andes_variant``).  With ESDC1A fixed,
  ANDES 2.0.0's ``TDS.init()`` still leaves nonzero residuals ("Initialization
  FAILED", then "Time step reduced to zero" at t = 0) in EXAC2 (``INT_y``,
  ``VR_y - VFE``), ESST4B (``vout = VB_y * PI2_y``) and HYGOV (gate position
  clamped at GMAX, ``dg``) devices.  gridsim initialises all of them.  These
  records are found by *probing* ANDES (load, power flow, ``TDS.init``, then
  every exciter / governor / stabiliser device whose equations have a residual
  above ``PROBE_TOL``, or whose initial state ANDES clamped at a limit, which
  leaves it off equilibrium) and replaced one by one -- exciter -> SEXS with ANDES's
  SEXS defaults, turbine-governor -> TGOV1 with the record's R (HYGOV, IEEEG1:
  R resp. 1/K) and ANDES's TGOV1 defaults -- and the probe is repeated until
  the initialisation is clean.  Every other record keeps its model.

Output goes to ``bench/out/`` (git-ignored): derived data of the third-party case
must not be committed.  Standard library only.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT_DIR = REPO_ROOT / "bench" / "out" / "activsg2000_andes_variant"

# ANDES 2.0.0 defaults (andes/models/governor/tgov1.py, andes/models/exciter/sexs.py).
ANDES_TGOV1_DEFAULTS = {"T1": 0.1, "VMAX": 1.2, "VMIN": 0.0, "T2": 0.2, "T3": 10.0, "Dt": 0.0}
ANDES_SEXS_DEFAULTS = {"TA/TB": 0.4, "TB": 5.0, "K": 20.0, "TE": 1.0, "EMIN": -99.0, "EMAX": 99.0}

# CON names, in DYR order (after BUS 'MODEL' ID), of the records touched here.
CONS = {
    "ESDC1A": ["TR", "KA", "TA", "TB", "TC", "VRMAX", "VRMIN", "KE", "TE", "KF", "TF1",
               "SWITCH", "E1", "SE1", "E2", "SE2"],
    "GGOV1": ["Rselect", "Flag", "R", "Tpelec", "maxerr", "minerr", "Kpgov", "Kigov", "Kdgov",
              "Tdgov", "Vmax", "Vmin", "Tact", "Kturb", "Wfnl", "Tb", "Tc", "Teng", "Tfload",
              "Kpload", "Kiload", "Ldref", "Dm", "Ropen", "Rclose", "Kimw", "Aset", "Ka", "Ta",
              "Trate", "db", "Tsa", "Tsb", "Rup", "Rdown"],
    "SCRX": ["TA/TB", "TB", "K", "TE", "EMIN", "EMAX", "CSWITCH", "rc/rfd"],
    "GENSAL": ["T'do", "T''do", "T''qo", "H", "D", "Xd", "Xq", "X'd", "X''d", "Xl", "S(1.0)",
               "S(1.2)"],
}

EXCITERS = {"IEEET1", "SEXS", "ESST4B", "EXAC1", "EXAC2", "ESAC1A", "ESAC6A", "ESDC1A",
            "ESDC2A", "EXPIC1", "SCRX", "EXST1"}
GOVERNORS = {"TGOV1", "HYGOV", "IEEEG1", "IEESGO", "GGOV1"}
STABILISERS = {"IEEEST"}
PROBE_TOL = 1e-3  # pu residual of any equation of a device after ANDES's TDS.init

RECORD_HEAD_RE = re.compile(r"^\s*(\d+)\s+'([^']+)'\s+(\S+)\s*(.*)$", re.S)


def _num(text: str) -> float:
    return float(text)


def _fmt(value: float) -> str:
    return repr(float(value)) if not float(value).is_integer() else f"{float(value):g}"


def family(model: str) -> str | None:
    """'exciter', 'governor', 'stabiliser' or None (machines and unknown models)."""
    if model in EXCITERS:
        return "exciter"
    if model in GOVERNORS:
        return "governor"
    if model in STABILISERS:
        return "stabiliser"
    return None


def generic_record(model: str, cons: list[str]) -> tuple[str, list[str], str]:
    """Replacement for a record ANDES cannot initialise: SEXS or TGOV1 with ANDES defaults."""
    if family(model) == "exciter":
        d = ANDES_SEXS_DEFAULTS
        return "SEXS", [_fmt(d[k]) for k in ("TA/TB", "TB", "K", "TE", "EMIN", "EMAX")], (
            f"{model} not initialised by ANDES: SEXS with ANDES defaults")
    if family(model) == "governor":
        if model == "HYGOV":
            r = _num(cons[0])
        elif model == "IEEEG1" and _num(cons[2]) != 0:  # ICONs IBUS, IM, then K
            r = 1.0 / _num(cons[2])
        elif model == "TGOV1":
            r = _num(cons[0])
        else:
            r = 0.05
        d = ANDES_TGOV1_DEFAULTS
        vals = [r, d["T1"], d["VMAX"], d["VMIN"], d["T2"], d["T3"], d["Dt"]]
        return "TGOV1", [_fmt(v) for v in vals], (
            f"{model} not initialised by ANDES: TGOV1 with R={r:g} and ANDES defaults")
    raise ValueError(f"no generic replacement for {model}")


def convert_record(model: str, cons: list[str], mode: str) -> tuple[str, list[str], str | None]:
    """Return (new model, new CON tokens, note) for one record; model unchanged if not mapped."""
    if model == "ESDC1A":
        c = dict(zip(CONS["ESDC1A"], cons))
        note = None
        if _num(c["TB"]) != _num(c["TC"]):
            note = f"inexact: TB={c['TB']} TC={c['TC']} (lead-lag dropped)"
        keep = ["TR", "KA", "TA", "VRMAX", "VRMIN", "KE", "TE", "KF", "TF1", "SWITCH",
                "E1", "SE1", "E2", "SE2"]
        return "IEEET1", [c[k] for k in keep], note
    if mode != "matched":
        return model, cons, None
    if model == "GGOV1":
        c = dict(zip(CONS["GGOV1"], cons))
        d = ANDES_TGOV1_DEFAULTS
        vals = [c["R"], d["T1"], d["VMAX"], d["VMIN"], d["T2"], d["T3"], d["Dt"]]
        return "TGOV1", [v if isinstance(v, str) else _fmt(v) for v in vals], None
    if model in ("ESAC6A", "EXPIC1"):
        d = ANDES_SEXS_DEFAULTS
        return "SEXS", [_fmt(d[k]) for k in ("TA/TB", "TB", "K", "TE", "EMIN", "EMAX")], None
    if model == "SCRX":
        c = dict(zip(CONS["SCRX"], cons))
        return "SEXS", [c[k] for k in ("TA/TB", "TB", "K", "TE", "EMIN", "EMAX")], (
            f"CSWITCH={c['CSWITCH']} rc/rfd={c['rc/rfd']} not representable")
    if model == "GENSAL":
        c = dict(zip(CONS["GENSAL"], cons))
        vals = [c["T'do"], c["T''do"], c["T'do"], c["T''qo"], c["H"], c["D"], c["Xd"], c["Xq"],
                c["X'd"], c["X'd"], c["X''d"], c["Xl"], c["S(1.0)"], c["S(1.2)"]]
        return "GENROU", vals, None
    return model, cons, None


def _gen_key(bus: str, mid: str) -> tuple[int, str]:
    return int(bus), mid.strip("'\" ").strip()


def write_variant(src_dyr: Path, out_dir: Path = DEFAULT_OUT_DIR, mode: str = "matched",
                  replace: dict | None = None, name: str | None = None) -> dict:
    """Write ``<out_dir>/ACTIVSg2000_andes_<mode>.dyr``; return a summary dict.

    ``replace`` maps (bus, machine id, family) to True for records to be replaced by
    ``generic_record`` (those ANDES cannot initialise).  The summary has ``path``,
    ``mode``, ``mapped`` ({"A->B": count}), ``dropped``
    (always {} here), ``models_before`` / ``models_after`` (record counts per model)
    and ``notes`` (per-record remarks, e.g. SCRX options that SEXS cannot express).
    """
    if mode not in ("matched", "minimal"):
        raise ValueError(f"unknown mode {mode!r}")
    text = Path(src_dyr).read_text(encoding="latin-1")
    out_records: list[str] = []
    mapped: dict[str, int] = {}
    before: dict[str, int] = {}
    after: dict[str, int] = {}
    notes: list[str] = []
    for record in text.split("/"):
        if not record.strip():
            continue
        head = RECORD_HEAD_RE.match(record)
        if head is None:
            raise ValueError(f"unparsed DYR record: {record.strip()[:80]!r}")
        bus, model, mid, rest = head.groups()
        model = model.strip().upper()
        cons = rest.split()
        before[model] = before.get(model, 0) + 1
        new_model, new_cons, note = convert_record(model, cons, mode)
        fam = family(new_model)
        if replace and fam and replace.get((*_gen_key(bus, mid), fam)):
            new_model, new_cons, note = generic_record(new_model, new_cons)
            key = f"{model}->{new_model} (ANDES init)"
            mapped[key] = mapped.get(key, 0) + 1
            after[new_model] = after.get(new_model, 0) + 1
            notes.append(f"{bus} {model} {mid}: {note}")
            out_records.append(_format_record(bus, new_model, mid, new_cons))
            continue
        after[new_model] = after.get(new_model, 0) + 1
        if new_model == model:
            out_records.append(record.strip("\n") + "/\n")
            continue
        key = f"{model}->{new_model}"
        mapped[key] = mapped.get(key, 0) + 1
        if note:
            notes.append(f"{bus} {model} {mid}: {note}")
        out_records.append(_format_record(bus, new_model, mid, new_cons))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = name or f"ACTIVSg2000_andes_{mode}"
    path = out_dir / f"{name}.dyr"
    header = (f"ACTIVSg2000 DYR variant for ANDES 2.0.0 ({mode}); generated by "
              "bench/activsg2000_andes_variant.py from " + str(src_dyr))
    # DYR has no comment syntax gridsim and ANDES both accept: keep the header out of the file.
    path.write_text("".join(out_records), encoding="latin-1")
    summary = {"path": str(path), "source": str(src_dyr), "mode": mode, "header": header,
               "mapped": mapped, "dropped": {}, "n_records": sum(before.values()),
               "models_before": dict(sorted(before.items())),
               "models_after": dict(sorted(after.items())), "notes": notes}
    (out_dir / f"{name}.json").write_text(json.dumps(summary, indent=2))
    return summary


def _format_record(bus: str, model: str, mid: str, cons: list[str]) -> str:
    lines, line = [], f"  {bus} '{model}' {mid}"
    for tok in cons:
        if len(line) + len(tok) + 2 > 100:
            lines.append(line)
            line = "  "
        line += "  " + tok
    lines.append(line + "  /")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# ANDES probe (runs under the ANDES venv's python: ``--probe-worker``)
# --------------------------------------------------------------------------

def probe_worker(raw: str, dyr: str, out: str, config_option: list[str]) -> None:
    """Load + PFlow + TDS.init in ANDES; write the devices with init residuals to ``out``."""
    import logging

    import andes
    import numpy as np

    andes.config_logger(stream_level=logging.ERROR, file=False)
    result: dict = {"config_option": config_option}
    ss = andes.load(raw, addfile=dyr, setup=False, no_output=True, default_config=True,
                    config_option=config_option or None)
    ss.setup()
    result["pflow_converged"] = bool(ss.PFlow.run())
    tds = ss.TDS
    tds.config.fixt, tds.config.shrinkt, tds.config.tstep = 1, 0, 1.0 / 120.0
    tds.config.no_tqdm = 1
    tds.init()
    gens = {}
    for sg in (ss.PV, ss.Slack):
        for idx, bus, sub in zip(sg.idx.v, sg.bus.v, sg.subidx.v):
            gens[idx] = (int(bus), str(sub).strip())
    machine = {}
    for mname in ("GENROU", "GENCLS"):
        mdl = ss.models[mname]
        for idx, gen in zip(mdl.idx.v, mdl.gen.v):
            machine[idx] = gens.get(gen)
    bad = []
    for name, mdl in ss.models.items():
        if mdl.n == 0 or not hasattr(mdl, "syn"):
            continue
        if mdl.group not in ("Exciter", "TurbineGov", "PSS"):
            continue
        worst = np.zeros(mdl.n)
        which = [""] * mdl.n
        for vname, var in list(mdl.states.items()) + list(mdl.algebs.items()):
            e = np.asarray(getattr(var, "e", []), dtype=float)
            if e.ndim != 1 or len(e) != mdl.n:
                continue
            big = np.abs(e) > worst
            for k in np.where(big)[0]:
                which[k] = vname
            worst = np.maximum(worst, np.abs(e))
        for k in np.where(worst > PROBE_TOL)[0]:
            bus_id = machine.get(mdl.syn.v[k])
            bad.append({"model": name, "dev": mdl.idx.v[k], "group": mdl.group,
                        "bus": bus_id[0] if bus_id else None, "id": bus_id[1] if bus_id else None,
                        "var": which[k], "residual": float(worst[k])})
    # devices whose initial state ANDES clamped at a limit (not an equilibrium: they drift)
    seen = {(b["model"], b["dev"]) for b in bad}
    for name, mdl in ss.models.items():
        if mdl.n == 0 or not hasattr(mdl, "syn") or mdl.group not in ("Exciter", "TurbineGov",
                                                                       "PSS"):
            continue
        pos = {idx: k for k, idx in enumerate(mdl.idx.v)}
        for item in mdl.discrete.values():
            for row in item.get_limit_report():
                if (name, row["idx"]) in seen:
                    continue
                seen.add((name, row["idx"]))
                bus_id = machine.get(mdl.syn.v[pos[row["idx"]]])
                bad.append({"model": name, "dev": row["idx"], "group": mdl.group,
                            "bus": bus_id[0] if bus_id else None,
                            "id": bus_id[1] if bus_id else None,
                            "var": f"{row['var']} clamped at {row['limit_name']}",
                            "residual": abs(float(row["unconstr"]) - float(row["limit_val"]))})
    result["bad"] = bad
    result["max_residual_f"] = float(np.abs(ss.dae.f).max()) if ss.dae.n else 0.0
    result["max_residual_g"] = float(np.abs(ss.dae.g).max()) if ss.dae.m else 0.0
    with open(out, "w") as handle:
        json.dump(result, handle, default=str)


def probe_andes(python: Path, raw: Path, dyr: Path, config_option: list[str],
                timeout: float = 600.0) -> dict:
    """Run ``probe_worker`` in a subprocess under ``python`` (the ANDES venv)."""
    import os
    import subprocess
    import tempfile

    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "probe.json"
        cmd = [str(python), str(Path(__file__).resolve()), "--probe-worker", str(raw), str(dyr),
               str(out)] + [f"--config-option={c}" for c in config_option]
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True,
                              timeout=timeout)
        if not out.exists():
            raise RuntimeError(f"ANDES probe failed (exit {proc.returncode}): "
                               f"{proc.stderr[-2000:]}")
        return json.loads(out.read_text())


GROUP_FAMILY = {"Exciter": "exciter", "TurbineGov": "governor", "PSS": "stabiliser"}


def build_andes_variant(raw: Path, src_dyr: Path, python: Path, out_dir: Path = DEFAULT_OUT_DIR,
                        mode: str = "matched", config_option: list[str] | None = None,
                        max_rounds: int = 5, log=print) -> dict:
    """``write_variant``, then probe ANDES and replace the records it cannot initialise.

    Repeats until ANDES's TDS.init leaves no device residual above PROBE_TOL (at most
    ``max_rounds`` probes).  Writes ``<out_dir>/ACTIVSg2000_andes_<mode>_init.dyr``.
    """
    config_option = list(config_option or [])
    replace: dict = {}
    rounds = []
    name = f"ACTIVSg2000_andes_{mode}_init"
    summary = write_variant(src_dyr, out_dir, mode, replace, name)
    for _ in range(max_rounds):
        probe = probe_andes(python, raw, Path(summary["path"]), config_option)
        bad = probe["bad"]
        rounds.append({"n_bad": len(bad), "bad": bad,
                       "max_residual_f": probe.get("max_residual_f"),
                       "max_residual_g": probe.get("max_residual_g")})
        counts: dict[str, int] = {}
        for b in bad:
            counts[b["model"]] = counts.get(b["model"], 0) + 1
        log(f"[variant] ANDES probe {len(rounds)}: {len(bad)} devices with init residual "
            f"> {PROBE_TOL:g} {counts or ''}")
        new = [b for b in bad if b["bus"] is not None and b["model"] not in ("SEXS", "TGOV1")]
        if not new:
            break
        for b in new:
            fam = GROUP_FAMILY.get(b["group"])
            if fam in ("exciter", "governor"):
                replace[(b["bus"], b["id"], fam)] = True
        summary = write_variant(src_dyr, out_dir, mode, replace, name)
    summary["probe_rounds"] = rounds
    summary["andes_config_option"] = config_option
    summary["init_clean"] = bool(rounds) and rounds[-1]["n_bad"] == 0
    Path(summary["path"]).with_suffix(".json").write_text(json.dumps(summary, indent=2,
                                                                      default=str))
    return summary


def describe(summary: dict) -> str:
    """One-paragraph human summary of ``write_variant``'s result."""
    maps = ", ".join(f"{k} x{v}" for k, v in summary["mapped"].items()) or "none"
    return (f"variant '{summary['mode']}': {summary['path']} ({summary['n_records']} records, "
            f"none dropped); mapped: {maps}; {len(summary['notes'])} notes")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--probe-worker":
        raw, dyr, out = argv[1:4]
        opts = [a.split("=", 1)[1] for a in argv[4:] if a.startswith("--config-option=")]
        probe_worker(raw, dyr, out, opts)
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dyr", type=Path, help="ACTIVSg2000.dyr")
    parser.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR)
    parser.add_argument("--mode", choices=("matched", "minimal"), default="matched")
    parser.add_argument("--probe", metavar="RAW", type=Path,
                        help="also probe ANDES with this RAW and replace the records it cannot "
                             "initialise (needs --andes-python)")
    parser.add_argument("--andes-python", type=Path,
                        default=REPO_ROOT / ".venv-andes" / "bin" / "python")
    parser.add_argument("--config-option", action="append", default=["PV.pv2pq=1"],
                        help="ANDES config_option for the probe (default PV.pv2pq=1)")
    args = parser.parse_args(argv)
    if args.probe:
        summary = build_andes_variant(args.probe, args.dyr, args.andes_python, args.out_dir,
                                      args.mode, args.config_option)
    else:
        summary = write_variant(args.dyr, args.out_dir, args.mode)
    print(describe(summary))
    for note in summary["notes"]:
        print("  note:", note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
