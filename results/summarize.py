#!/usr/bin/env python3
"""Tables and comparison figures of results/README.md from the committed runs
(results/<case>/<run>/train_summary.json, eval/summary.json, eval/details.json, eval/eval.csv).

    .venv/bin/python results/summarize.py > results/summary.md

writes the comparison figures results/ieee9/smoothness.png and results/ACTIVSg2000/fig16.png
(when those runs exist) and prints the tables."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
BAND = (0.98, 1.02)


def fmt_t(x) -> str:
    return "never" if x is None else f"{x:.0f} s"


def load_csv(run: Path) -> dict[str, dict[str, list[float]]]:
    """eval.csv -> {"agent"|"baseline": {column: values}}."""
    out: dict[str, dict[str, list[float]]] = {}
    with open(run / "eval" / "eval.csv") as f:
        for row in csv.DictReader(f):
            d = out.setdefault(row.pop("run"), {})
            for k, v in row.items():
                d.setdefault(k, []).append(float(v))
    return out


def training_table(rs: list[Path]) -> None:
    print("| run | reward | episodes | wall time | simulation (server) | learning | final moving-average return |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for r in rs:
        t = json.loads((r / "train_summary.json").read_text())
        ts = t["time_s"]
        kind = {"REWARD_KIND_EQ9": "(9)", "REWARD_KIND_EQ12": "(12)", "REWARD_KIND_EQ14": "(14)"}.get(t["reward"].get("kind", ""), "?")
        print(
            f"| {r.name} | {kind} | {t['episodes']} | {ts['total'] / 60:.1f} min | {100 * ts['simulation'] / ts['total']:.0f} % "
            f"({100 * ts['of_which_server_simulating'] / ts['total']:.0f} %) | {100 * ts['learning'] / ts['total']:.0f} % | {t['final_moving_avg']:.3f} |"
        )


def test_table(rs: list[Path]) -> None:
    print("| run | test | bus | final V, pu | min V, pu | back in 0.98-1.02 after | total variation after the step, pu | return |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for r in rs:
        s = json.loads((r / "eval" / "summary.json").read_text())
        d = json.loads((r / "eval" / "details.json").read_text())
        dist = s["eval_args"][s["eval_args"].index("--disturbance") + 1]
        ret = d["return"]
        for k, b in enumerate(s["monitored_buses"]):
            a, n = s["agent"][str(b)], s["baseline"][str(b)]
            rt = f"{ret['agent']:.3f} / {ret['baseline']:.3f}" if k == 0 else ""
            print(
                f"| {r.name if k == 0 else ''} | {dist if k == 0 else ''} | {b} | {a['final_vm']:.4f} / {n['final_vm']:.4f} "
                f"| {a['min_vm']:.4f} / {n['min_vm']:.4f} | {fmt_t(a['time_to_band_s'])} / {fmt_t(n['time_to_band_s'])} "
                f"| {a['total_variation_pu']:.4f} / {n['total_variation_pu']:.4f} | {rt} |"
            )


def per_step_table(r: Path) -> None:
    """For a test with several disturbances: after each, the minimum and the time back in the band
    before the next one, and the voltage just before the next (or at the end)."""
    d = json.loads((r / "eval" / "details.json").read_text())
    times = sorted({float(x["time_s"]) for x in d["disturbances"]})
    if len(times) < 2:
        return
    s = json.loads((r / "eval" / "summary.json").read_text())
    data = load_csv(r)
    print(f"\n{r.parent.name}/{r.name}, after each load step (agent / no agent):\n")
    print("| bus | step at | min V, pu | back in band after | V before the next step / at the end, pu |")
    print("|---:|---:|---:|---:|---:|")
    for b in s["monitored_buses"]:
        for k, t0 in enumerate(times):
            t1 = times[k + 1] if k + 1 < len(times) else float("inf")
            cells = []
            for run in ("agent", "baseline"):
                t, v = data[run]["t_s"], data[run][f"vm_bus{b}"]
                idx = [i for i, ti in enumerate(t) if t0 - 1e-9 <= ti < t1 - 1e-9 or (t1 == float("inf") and ti >= t0)]
                seg = [v[i] for i in idx]
                outside = [i for i in idx if not BAND[0] <= v[i] <= BAND[1]]
                if not outside:
                    back = "0 s"
                elif outside[-1] == idx[-1]:
                    back = "not yet"
                else:
                    back = f"{t[outside[-1] + 1] - t0:.0f} s"
                cells.append((min(seg), back, seg[-1]))
            (ma, ba, ea), (mn, bn, en) = cells
            print(f"| {b} | {t0:.0f} s | {ma:.4f} / {mn:.4f} | {ba} / {bn} | {ea:.4f} / {en:.4f} |")


def comparison_figure(runs: list[Path], bus: int, out: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    base = None
    for r in runs:
        data = load_csv(r)
        ax.plot(data["agent"]["t_s"], data["agent"][f"vm_bus{bus}"], marker=".", label=f"agent, {r.name}")
        base = base or data["baseline"]
    if base is not None:
        ax.plot(base["t_s"], base[f"vm_bus{bus}"], "k--", label="no agent (Vref held)")
    ax.axhspan(*BAND, color="tab:green", alpha=0.1, label="0.98-1.02 pu")
    ax.set_xlabel("time, s")
    ax.set_ylabel(f"V bus {bus}, pu")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> int:
    runs = sorted(p.parent.parent for p in ROOT.glob("*/*/eval/summary.json"))
    if not runs:
        print("no runs under results/", file=sys.stderr)
        return 1
    by_case: dict[str, list[Path]] = {}
    for r in runs:
        by_case.setdefault(r.parent.name, []).append(r)
    for case, rs in by_case.items():
        print(f"### {case}: training\n")
        training_table(rs)
        print(f"\n### {case}: test (agent / no agent, Vref held)\n")
        test_table(rs)
        for r in rs:
            per_step_table(r)
        print()
    nine = {r.name: r for r in by_case.get("ieee9", [])}
    pick = [nine[n] for n in ("case1-deviation", "case2-history", "case3-rate") if n in nine]
    if pick:
        comparison_figure(pick, 8, ROOT / "ieee9" / "smoothness.png", "IEEE 9-bus, +90 Mvar at bus 8 at 5 s: bus 8")
    big = by_case.get("ACTIVSg2000", [])
    if big:
        comparison_figure(big, 7068, ROOT / "ACTIVSg2000" / "fig16.png", "ACTIVSg2000, +230 Mvar at 7069 at 5 s: bus 7068")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
