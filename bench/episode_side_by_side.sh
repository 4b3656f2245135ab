#!/usr/bin/env bash
# The README's ACTIVSg2000 +230 Mvar 55 s episode with two or more gridsim binaries, side by side:
# RUNS alternating rounds (each binary once per round, in turn), the best and the median of the
# "simulated ... s wall" figure (the stepping alone; parsing and the power flow are not in it),
# then, with --instructions, valgrind's callgrind count of the same command to 10 s (deterministic,
# unlike the time on a shared host).
#
# Usage: bench/episode_side_by_side.sh [--runs N] [--instructions] [--integration ab2|heun] BIN...
#   e.g. bench/episode_side_by_side.sh --runs 10 --instructions /tmp/old/gridsim target/release/gridsim
# (--integration needs binaries that have the flag; without it each runs its own default.)
# The case directory is $GRIDSIM_ACTIVSG2000_DIR (default ../shared/cases/ACTIVSg2000).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=10
instructions=0
integration=()
bins=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --instructions) instructions=1; shift ;;
    --integration) integration=(--integration "$2"); shift 2 ;;
    -h|--help) sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
    *) bins+=("$1"); shift ;;
  esac
done
[ ${#bins[@]} -ge 1 ] || { echo "no gridsim binary given (see --help)" >&2; exit 2; }
[[ "$runs" =~ ^[1-9][0-9]*$ ]] || { echo "--runs $runs: expected a positive whole number" >&2; exit 2; }
for b in "${bins[@]}"; do
  [ -x "$b" ] || { echo "$b: not an executable gridsim binary (cargo build --release -p gridsim --bins)" >&2; exit 2; }
done
D=${GRIDSIM_ACTIVSG2000_DIR:-../shared/cases/ACTIVSg2000}
[ -f "$D/ACTIVSg2000.RAW" ] || { echo "$D/ACTIVSg2000.RAW not found (set GRIDSIM_ACTIVSG2000_DIR)" >&2; exit 2; }
episode() { # BIN T_END [wrapper...]
  local bin=$1 t_end=$2
  shift 2
  "$@" "$bin" simulate --raw "$D/ACTIVSg2000.RAW" --dyr "$D/ACTIVSg2000.dyr" --events cases/ACTIVSg2000/test230.events.toml \
    --t-end "$t_end" --channel vm:7068 --out /dev/null "${integration[@]}" 2>&1
}
declare -A times
for ((r = 1; r <= runs; r++)); do
  for b in "${bins[@]}"; do
    out=$(episode "$b" 55) || { echo "$b failed: $(tail -1 <<<"$out")" >&2; exit 1; }
    t=$(sed -n 's/.* \([0-9.]*\) s wall.*/\1/p' <<<"$out")
    [ -n "$t" ] || { echo "$b: no 'simulated ... s wall' line (a binary older than the figure?)" >&2; exit 1; }
    times[$b]="${times[$b]:-} $t"
  done
done
printf '%-50s %8s %8s   %s\n' binary best median "all runs (s, stepping only)"
for b in "${bins[@]}"; do
  read -r -a ts <<<"${times[$b]}"
  sorted=$(printf '%s\n' "${ts[@]}" | sort -n)
  best=$(head -1 <<<"$sorted")
  median=$(sed -n "$(((${#ts[@]} + 1) / 2))p" <<<"$sorted")
  printf '%-50s %8s %8s   %s\n' "$b" "$best" "$median" "${ts[*]}"
done
if [ "$instructions" = 1 ]; then
  command -v valgrind >/dev/null || { echo "valgrind is not installed" >&2; exit 1; }
  echo
  printf '%-50s %16s\n' binary "instructions to 10 s (whole process)"
  for b in "${bins[@]}"; do
    n=$(episode "$b" 10 valgrind --tool=callgrind --callgrind-out-file=/dev/null | awk '/refs:/ {gsub(",", "", $NF); print $NF}')
    printf '%-50s %16s\n' "$b" "$n"
  done
fi
