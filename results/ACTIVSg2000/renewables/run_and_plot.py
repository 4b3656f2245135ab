#!/usr/bin/env python3
"""V7068 through the study's +230 Mvar episode (cases/ACTIVSg2000/test230.events.toml, 55 s) with
and without the renewable units of ACTIVSg2000 modelled (cases/ACTIVSg2000/renewables.dyr), with
the same gridsim binary, run one after the other. Writes, next to this script:
  v7068_without.csv, v7068_with.csv   the two runs' channel vm:7068
  timings.json                        the wall time each run reports ("simulated ... s wall")
  v7068_renewables.png                the figure
Usage (from the repository root):
  /work/main/.venv/bin/python results/ACTIVSg2000/renewables/run_and_plot.py [GRIDSIM_BIN]
GRIDSIM_BIN defaults to target/debug/gridsim (the optimised dev profile); the case folder to
$GRIDSIM_ACTIVSG2000_DIR or ../shared/cases/ACTIVSg2000.
"""
import csv
import json
import os
import re
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.abspath(os.path.join(here, "..", "..", ".."))
binary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "target", "debug", "gridsim")
case = os.environ.get("GRIDSIM_ACTIVSG2000_DIR", os.path.join(root, "..", "shared", "cases", "ACTIVSg2000"))
base = [binary, "simulate", "--raw", os.path.join(case, "ACTIVSg2000.RAW"), "--dyr", os.path.join(case, "ACTIVSg2000.dyr")]
tail = ["--events", os.path.join(root, "cases", "ACTIVSg2000", "test230.events.toml"), "--t-end", "55", "--channel", "vm:7068"]
runs = {
    "without": base + tail,
    "with": base + ["--dyr", os.path.join(root, "cases", "ACTIVSg2000", "renewables.dyr")] + tail,
}
timings = {}
series = {}
for name, cmd in runs.items():
    out = os.path.join(here, f"v7068_{name}.csv")
    p = subprocess.run(cmd + ["--out", out], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{name}: exit {p.returncode}\n{p.stderr}")
    m = re.search(r"simulated ([0-9.]+) s in (\d+) steps, ([0-9.]+) s wall", p.stderr)
    timings[name] = {"simulated_s": float(m.group(1)), "steps": int(m.group(2)), "wall_s": float(m.group(3)), "init": p.stderr.splitlines()[0], "summary": m.group(0) + p.stderr[m.end():].splitlines()[0]}
    with open(out) as f:
        rows = list(csv.reader(f))[1:]
    series[name] = ([float(r[0]) for r in rows], [float(r[1]) for r in rows])
    t, v = series[name]
    print(f"{name:8s} renewables: wall {timings[name]['wall_s']:.2f} s; V7068 at 4.9 s {v[int(4.9 * 120)]:.5f}, min {min(v):.5f}, at 55 s {v[-1]:.5f} pu")
with open(os.path.join(here, "timings.json"), "w") as f:
    json.dump(timings, f, indent=1)

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, (ax, dx) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
labels = {"without": "renewables as constant sources (ACTIVSg2000.dyr only)", "with": "renewables modelled (+ renewables.dyr: REGCA1/REECx1/REPCA1)"}
for name, style in (("without", "-"), ("with", "--")):
    t, v = series[name]
    ax.plot(t, v, style, label=labels[name])
ax.set_ylabel("V7068 EL CAMPO 0 (pu)")
ax.set_title("ACTIVSg2000, +230 Mvar at bus 7069 at 5 s")
ax.grid(True, alpha=0.3)
ax.legend(fontsize=8)
(t, vw), (_, vo) = series["with"], series["without"]
dx.plot(t, [1000.0 * (a - b) for a, b in zip(vw, vo)], color="k")
dx.set_ylabel("with − without (1e-3 pu)")
dx.set_xlabel("time (s)")
dx.grid(True, alpha=0.3)
fig.tight_layout()
fig.savefig(os.path.join(here, "v7068_renewables.png"), dpi=120)
