#!/usr/bin/env bash
# Coverage-guided fuzzing of the readers and the server's request path (cargo-fuzz, libFuzzer):
#   scripts/fuzz.sh [SECONDS] [TARGET...]   (default: 60 s each, every target)
# Targets (fuzz/fuzz_targets/, bodies in server/src/fuzzing.rs): raw, dyr, events, scenario,
# request. Each starts from a seed corpus made of the project's real files (cases/, and the PSS/E
# validation inputs and ACTIVSg2000 from ../shared when present) plus fuzz/seeds/ and
# fuzz/regressions/, runs for SECONDS with a 1 s per-input timeout and a 2 GiB memory limit, and
# prints its executions, executions per second, the coverage reached (libFuzzer's cov/ft
# counters) and the corpus size. A crash, hang (over 1 s per input) or out-of-memory leaves
# its input in fuzz/artifacts/<target>/ and makes the script exit 1: fix it, then minimise it
# (`cd fuzz && cargo fuzz tmin --sanitizer none -O -a TARGET artifacts/TARGET/FILE`) and copy it
# to fuzz/regressions/<target>/ (tests/fuzz_regressions.rs replays those in the normal test
# suite, no fuzzer needed). Hangs are judged on CPU time: libFuzzer's timeout counts wall-clock
# time, so a timeout's input is replayed alone and, when that takes under 1 s of CPU, set aside
# in fuzz/out/unconfirmed/ (machine load, reported) while the run goes on for the time left.
#
# Runs on the stable toolchain: the fuzz build is release-optimised with debug assertions and
# overflow checks on, libFuzzer's coverage instrumentation (stable -C flags) and no sanitizer.
# All targets are built once (fuzz/target/, reused by later runs), then run one after the other
# under `nice`.
# Environment:
#   FUZZ_SANITIZER=address   build with AddressSanitizer instead; -Zsanitizer is a nightly-only
#                            flag, so this needs `cargo +nightly` (used when installed, else the
#                            script stops with exit 2). Its builds go to fuzz/target-asan/.
#   GRIDSIM_SHARED_DIR       where the shared cases and validation inputs are (default ../shared)
#   CARGO_BUILD_JOBS         cargo's build jobs, as for any cargo build
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(raw dyr events scenario request)
shared=${GRIDSIM_SHARED_DIR:-../shared}
sanitizer=${FUZZ_SANITIZER:-none}

case $sanitizer in
  none) toolchain=() target_dir=target ;;
  address)
    if ! cargo +nightly --version >/dev/null 2>&1; then
      echo "fuzz.sh: FUZZ_SANITIZER=address needs the nightly toolchain (-Zsanitizer); run without it for the stable, sanitizer-free build" >&2
      exit 2
    fi
    toolchain=(+nightly) target_dir=target-asan ;;
  *) echo "fuzz.sh: FUZZ_SANITIZER must be none or address, not '$sanitizer'" >&2; exit 2 ;;
esac
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz.sh: installing cargo-fuzz"
  nice -n 10 cargo install --locked cargo-fuzz
fi
# The same build options for `build` and `run`, so that `run` reuses the build.
build_opts=(--sanitizer "$sanitizer" --release --debug-assertions --target-dir "$target_dir")

echo "== fuzz: building ${targets[*]} (sanitizer $sanitizer)"
# (cargo fuzz build takes one target or all of them: build all when several are asked for.)
if [ ${#targets[@]} -eq 1 ]; then
  (cd fuzz && nice -n 10 cargo "${toolchain[@]}" fuzz build "${build_opts[@]}" "${targets[0]}")
else
  (cd fuzz && nice -n 10 cargo "${toolchain[@]}" fuzz build "${build_opts[@]}")
fi

# Seed corpora (copies: libFuzzer adds the inputs it finds to the first corpus folder).
for t in "${targets[@]}"; do
  mkdir -p "fuzz/corpus/$t"
  case $t in
    raw) find cases "$shared/validation" "$shared/cases" -iname '*.raw' -size -4M 2>/dev/null ;;
    dyr) find cases "$shared/validation" "$shared/cases" -iname '*.dyr' 2>/dev/null ;;
    events) find cases -name '*.events.toml' ;;
    scenario) find cases -name 'scenario.toml' ;;
    request) find fuzz/seeds/request -type f ;;
  esac | while read -r f; do cp "$f" "fuzz/corpus/$t/$(echo "$f" | tr '/' '_')"; done
done

# CPU seconds (user + system) that a command takes: the hang limit is judged on these, since
# libFuzzer's -timeout is wall-clock time and a niced run on a loaded machine can wait that long.
cpu_seconds() {
  ( "$@" >/dev/null 2>&1; times ) | tail -1 | awk '{ t = 0; for (i = 1; i <= 2; i++) { split($i, a, "m"); t += a[1] * 60 + a[2] } printf "%.2f", t }'
}
host=$(rustc -vV | sed -n 's/^host: //p')

mkdir -p fuzz/out
status=0
summary=()
for t in "${targets[@]}"; do
  echo "== fuzz: $t ($secs s)"
  log="fuzz/out/$t.log"
  : >"$log"
  bin="fuzz/$target_dir/$host/release/$t"
  dirs=("corpus/$t")
  for d in "seeds/$t" "regressions/$t"; do [ -d "fuzz/$d" ] && dirs+=("$d"); done
  result=ok
  notes=""
  start=$SECONDS
  # One libFuzzer run for the whole time, unless it stops on a timeout that its input does not
  # reproduce (under 1 s of CPU when replayed alone): that input goes to fuzz/out/unconfirmed/
  # and the run goes on for the time left. Crashes, out-of-memory and confirmed hangs stop it.
  while left=$((secs - (SECONDS - start))); [ "$left" -gt 0 ]; do
    touch "fuzz/out/.mark-$t"
    if (cd fuzz && nice -n 10 cargo "${toolchain[@]}" fuzz run "${build_opts[@]}" "$t" "${dirs[@]}" -- \
          -max_total_time="$left" -timeout=1 -rss_limit_mb=2048 -print_final_stats=1) >>"$log" 2>&1; then
      break
    fi
    found=$(find "fuzz/artifacts/$t" -type f -newer "fuzz/out/.mark-$t" 2>/dev/null || true)
    if [ -z "$found" ]; then
      result="FAILED (no input left behind; log $log)"
      status=1
      break
    fi
    real=0
    for a in $found; do
      if [[ $(basename "$a") == timeout-* ]]; then
        cpu=$(cpu_seconds timeout 60 "$bin" "$a")
        if awk -v c="$cpu" 'BEGIN { exit !(c < 1) }'; then
          mkdir -p fuzz/out/unconfirmed
          mv "$a" "fuzz/out/unconfirmed/$t-$(basename "$a")"
          notes+=" (a wall-clock timeout not reproduced: ${cpu} s CPU alone; fuzz/out/unconfirmed/)"
          echo "fuzz.sh: $t: timeout not reproduced (${cpu} s CPU when replayed alone): machine load; going on" >&2
          continue
        fi
        notes+=" (hang confirmed: ${cpu} s CPU alone)"
      fi
      real=1
    done
    if [ "$real" = 1 ]; then
      result="FOUND A PROBLEM (input in fuzz/artifacts/$t/; log $log)"
      status=1
      break
    fi
  done
  rm -f "fuzz/out/.mark-$t"
  elapsed=$((SECONDS - start))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | awk '{ s += $1 } END { print s + 0 }')
  rate=$(( execs / (elapsed > 0 ? elapsed : 1) ))
  cov=$(grep -Eo 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1 || echo "cov: ?")
  corpus=$(find "fuzz/corpus/$t" -type f | wc -l)
  summary+=("$(printf '%-9s %-8s executions %-10s %6s exec/s  %s  corpus %s%s' "$t" "$result" "$execs" "$rate" "$cov" "$corpus" "$notes")")
  echo "${summary[-1]}"
done
echo "== fuzz summary ($secs s per target, sanitizer $sanitizer)"
printf '%s\n' "${summary[@]}"
exit $status
