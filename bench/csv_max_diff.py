#!/usr/bin/env python3
"""Largest absolute difference between two `gridsim simulate` CSVs of the same channels.

Usage: python3 bench/csv_max_diff.py A.csv B.csv

Rows are matched by position (the same time steps), columns by header name; only the columns in
both files are compared. Prints the largest |A - B| with its time and channel, and exits 1 when
the files share no channel or have different row counts. Standard library only.
"""
import csv
import sys


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        sys.exit(f"{path}: empty file")
    return rows[0], rows[1:]


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__.strip().splitlines()[2])
    (ha, ra), (hb, rb) = read(argv[0]), read(argv[1])
    shared = [name for name in ha[1:] if name in hb]
    if not shared:
        print(f"{argv[0]} and {argv[1]} share no channel", file=sys.stderr)
        return 1
    if len(ra) != len(rb):
        print(f"row counts differ: {len(ra)} and {len(rb)}", file=sys.stderr)
        return 1
    ia = {name: k for k, name in enumerate(ha)}
    ib = {name: k for k, name in enumerate(hb)}
    worst = (0.0, ra[0][0] if ra else "-", shared[0])
    for line, (a, b) in enumerate(zip(ra, rb), start=2):
        for name in shared:
            try:
                d = abs(float(a[ia[name]]) - float(b[ib[name]]))
            except (ValueError, IndexError) as e:
                print(f"line {line}, channel {name}: {e}", file=sys.stderr)
                return 1
            if d > worst[0]:
                worst = (d, a[0], name)
    print(f"{len(shared)} channels, {len(ra)} rows: max |A - B| = {worst[0]:.3e} at t = {worst[1]} s, {worst[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
