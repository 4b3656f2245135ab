#!/usr/bin/env bash
# Instructions per 9-bus integration step of a gridsim binary, deterministic (valgrind's
# callgrind): the +90 Mvar episode to 55 s less the same to 5 s, over the 6,000 steps between
# (setup, parsing and the power flow cancel; the CSV writing of one channel stays in, about the
# same for every binary). Usage: bench/instructions_per_step.sh [target/release/gridsim]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/gridsim}
command -v valgrind >/dev/null || { echo "valgrind is not installed" >&2; exit 1; }
[ -x "$bin" ] || { echo "$bin: no gridsim binary (cargo build --release -p gridsim --bins)" >&2; exit 1; }
count() {
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" simulate --raw cases/ieee9/ieee9.raw \
    --dyr cases/ieee9/ieee9.dyr --events cases/ieee9/test90.events.toml --t-end "$1" --channel vm:8 2>&1 >/dev/null |
    awk '/refs:/ {gsub(",", "", $NF); print $NF}'
}
a=$(count 5)
b=$(count 55)
echo "$bin: $a instructions to 5 s, $b to 55 s: $(((b - a) / 6000)) per integration step"
