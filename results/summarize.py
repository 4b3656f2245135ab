#!/usr/bin/env python3
"""Tables of results/README.md from the committed runs: results/<case>/<run>/train_summary.json
and eval/summary.json. Usage: python3 results/summarize.py > results/summary.md"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent


def fmt_t(x) -> str:
    return "never" if x is None else f"{x:.0f} s"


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
        print("| run | reward | episodes | wall time | simulation | learning | final moving-average return |")
        print("|---|---|---:|---:|---:|---:|---:|")
        for r in rs:
            t = json.loads((r / "train_summary.json").read_text())
            ts = t["time_s"]
            kind = t["reward"].get("kind", "").replace("REWARD_KIND_", "").lower()
            print(
                f"| {r.name} | {kind} | {t['episodes']} | {ts['total'] / 60:.1f} min | {100 * ts['simulation'] / ts['total']:.0f} % "
                f"| {100 * ts['learning'] / ts['total']:.0f} % | {t['final_moving_avg']:.3f} |"
            )
        print(f"\n### {case}: test (agent / no agent, Vref held)\n")
        print("| run | test | bus | final V, pu | min V, pu | back in 0.98-1.02 after | total variation after the step, pu | return |")
        print("|---|---|---:|---:|---:|---:|---:|---:|")
        for r in rs:
            s = json.loads((r / "eval" / "summary.json").read_text())
            d = json.loads((r / "eval" / "details.json").read_text())
            dist = s["eval_args"][s["eval_args"].index("--disturbance") + 1]
            ret = d["return"]
            for k, b in enumerate(s["monitored_buses"]):
                a, n = s["agent"][str(b)], s["baseline"][str(b)]
                tv = f"{a['total_variation_pu']:.4f} / {n['total_variation_pu']:.4f}" if "total_variation_pu" in a else ""
                rt = f"{ret['agent']:.3f} / {ret['baseline']:.3f}" if k == 0 else ""
                print(
                    f"| {r.name if k == 0 else ''} | {dist if k == 0 else ''} | {b} | {a['final_vm']:.4f} / {n['final_vm']:.4f} "
                    f"| {a['min_vm']:.4f} / {n['min_vm']:.4f} | {fmt_t(a['time_to_band_s'])} / {fmt_t(n['time_to_band_s'])} | {tv} | {rt} |"
                )
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
