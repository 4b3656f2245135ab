#!/usr/bin/env python3
"""Tunes the gain Ki of `gridsim-eval --baseline integral` once, on the case's training
disturbances (its random load steps, drawn with server seeds of their own, none of them a training
or a held-out evaluation episode's, and not the test presets), and writes the sweep to
results/<case>/integral_sweep.json (and a markdown table to stdout).

    .venv/bin/python results/tune_integral.py                 # ieee9, 30 disturbances, both signals
    .venv/bin/python results/tune_integral.py --case ACTIVSg2000 --case-dir ../shared/cases --episodes 10

The law (gridsim_client.evaluate.IntegralController): after each 1 s agent step every controlled
Vref moves by Ki * dt * (1 - y), y the minimum or the mean of the monitored voltages (both signals
are swept), clipped to the Vref bounds. Criterion: the mean over the disturbances of the
integrated absolute deviation of the monitored voltages after the step,
IAE = sum_k mean_b |V_b(k) - 1| * dt (the c1 term of reward (9), the voltage the controller is
there to regulate); the chosen (signal, Ki) has the lowest mean IAE. The other columns (return
under reward (9) with its action cost, episodes with every monitored bus inside 0.98-1.02 at the
end, time to band, total variation and peak rate) are recorded beside it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent / "client-py" / "src"))

from gridsim_client.env import GridSimEnv  # noqa: E402
from gridsim_client.evaluate import integral_controller, metrics, run_once  # noqa: E402

BAND = (0.98, 1.02)
DEFAULT_GAINS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
#: Tag of the tuning seeds: np.random.SeedSequence([TAG, i]). Training episodes draw theirs from
#: SeedSequence([run seed, episode]) and the held-out evaluations from [run seed, 2**31 + i]
#: with small run seeds, so these never coincide with either.
TAG = 2**40 + 18


def tuning_seeds(n: int) -> list[int]:
    return [int(np.random.SeedSequence([TAG, i]).generate_state(1, np.uint64)[0] >> np.uint64(1)) for i in range(n)]


def main(argv: list[str] | None = None) -> int:
    from gridsim_client._server import local_server_args, target_or_local

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case", default="ieee9")
    p.add_argument("--episodes", type=int, default=30, help="training disturbances per gain (default 30)")
    p.add_argument("--gains", type=float, nargs="+", default=list(DEFAULT_GAINS))
    p.add_argument("--signals", nargs="+", choices=("min", "mean"), default=["min", "mean"])
    p.add_argument("--target", default=None)
    p.add_argument("--case-dir", action="append", default=None)
    p.add_argument("--out", default=None, help="default results/<case>/integral_sweep.json")
    a = p.parse_args(argv)
    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    seeds = tuning_seeds(a.episodes)
    rows = []
    with target_or_local(a.target, log=log, args=local_server_args(a.case_dir)) as target:
        env = GridSimEnv(target, case=a.case, reward="deviation")
        try:
            buses = env.monitored_buses
            for signal, ki in [(sig, k) for sig in a.signals for k in a.gains]:
                ctl = integral_controller(env, ki, signal)
                iae, ret, ttb, tv, pr, in_band, dist = [], [], [], [], [], [], []
                for s in seeds:
                    r = run_once(env, s, controller=ctl)
                    d = r["disturbances"]
                    t0 = min(float(x.get("time_s", 0.0)) for x in d) if d else float(r["t"][0])
                    sel = r["t"] >= t0 - 1e-9
                    dt = env.agent_step_s
                    iae.append(float(np.abs(r["vm"][sel] - ctl.target).mean(axis=1).sum() * dt))
                    ret.append(float(r["reward"].sum()))
                    m = metrics(r, buses, BAND, t0)
                    times = [m[str(b)]["time_to_band_s"] for b in buses]
                    in_band.append(all(x is not None for x in times))
                    ttb.append(max(x for x in times if x is not None) if all(x is not None for x in times) else None)
                    tv.append(float(np.mean([m[str(b)]["total_variation_pu"] for b in buses])))
                    pr.append(float(max(m[str(b)]["peak_rate_pu_per_s"] for b in buses)))
                    dist.append([(x["bus"], x["delta_q_mvar"]) for x in d])
                ok = [x for x in ttb if x is not None]
                row = {
                    "signal": signal,
                    "ki": ki,
                    "mean_iae": float(np.mean(iae)),
                    "mean_return_eq9": float(np.mean(ret)),
                    "episodes_in_band_at_end": int(sum(in_band)),
                    "mean_time_to_band_s": float(np.mean(ok)) if ok else None,
                    "max_time_to_band_s": float(np.max(ok)) if ok else None,
                    "mean_total_variation_pu": float(np.mean(tv)),
                    "max_peak_rate_pu_per_s": float(np.max(pr)),
                }
                rows.append(row)
                log(f"{signal} Ki {ki:g}: mean IAE {row['mean_iae']:.4f}, in band at the end {row['episodes_in_band_at_end']}/{len(seeds)}, return (9) {row['mean_return_eq9']:.4f}")
        finally:
            env.close()
    best = min(rows, key=lambda r: r["mean_iae"])
    out = Path(a.out or ROOT / a.case / "integral_sweep.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "case": a.case,
        "law": "after each agent step, every controlled Vref += Ki * dt * (1 - y), y the min or the mean of the monitored voltages, clipped to the Vref bounds",
        "criterion": "lowest mean IAE (sum over the steps after the disturbance of the mean |V - 1| of the monitored buses, times dt)",
        "disturbances": "the case's training distribution (random load step), server seeds tuning_seeds(n) of results/tune_integral.py",
        "monitored_buses": buses,
        "episodes": len(seeds),
        "server_seeds": seeds,
        "disturbances_drawn": dist,
        "sweep": rows,
        "chosen_ki": best["ki"],
        "chosen_signal": best["signal"],
        "command": "results/tune_integral.py " + " ".join(argv if argv is not None else sys.argv[1:]),
    }
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print("| signal | Ki, 1/s | mean IAE, pu·s | return (9) | all buses in band at the end | mean / max time to band | mean total variation, pu | max peak rate, pu/s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    f = lambda x: "-" if x is None else f"{x:.0f} s"  # noqa: E731
    for r in rows:
        mark = " **(chosen)**" if r is best else ""
        print(f"| {r['signal']} | {r['ki']:g}{mark} | {r['mean_iae']:.4f} | {r['mean_return_eq9']:.3f} | {r['episodes_in_band_at_end']}/{len(seeds)} | {f(r['mean_time_to_band_s'])} / {f(r['max_time_to_band_s'])} | {r['mean_total_variation_pu']:.4f} | {r['max_peak_rate_pu_per_s']:.4f} |")
    log(f"chosen: {best['signal']} signal, Ki {best['ki']:g} (wrote {out})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
