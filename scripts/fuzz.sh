#!/usr/bin/env bash
# Coverage-guided fuzzing of the readers and the server's request path (cargo-fuzz, libFuzzer):
#   scripts/fuzz.sh [SECONDS] [TARGET...]   (default: 60 s each, every target)
# Targets (fuzz/fuzz_targets/, bodies in server/src/fuzzing.rs): raw, dyr, events, scenario,
# request. Each starts from a seed corpus made of the project's real files (cases/, and the PSS/E
# validation inputs and ACTIVSg2000 from ../shared when present) plus fuzz/seeds/ and
# fuzz/regressions/, runs for SECONDS with a 1 s per-input timeout and a 2 GiB memory limit, and
# prints its executions per second and the coverage reached (libFuzzer's cov/ft counters). A crash,
# hang or out-of-memory leaves its input in fuzz/artifacts/<target>/ and makes the script exit 1:
# fix it, then copy the input to fuzz/regressions/<target>/ (tests/fuzz_regressions.rs replays
# those in the normal test suite, no fuzzer needed).
# Needs the nightly toolchain (the sanitizer flags) and cargo-fuzz (installed here if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(raw dyr events scenario request)
shared=${GRIDSIM_SHARED_DIR:-../shared}

if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "fuzz.sh: needs the nightly toolchain (rustup toolchain install nightly)" >&2
  exit 2
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz.sh: installing cargo-fuzz"
  cargo install --locked cargo-fuzz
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

mkdir -p fuzz/out
status=0
summary=()
for t in "${targets[@]}"; do
  echo "== fuzz: $t ($secs s)"
  log="fuzz/out/$t.log"
  if (cd fuzz && cargo +nightly fuzz run "$t" "corpus/$t" "seeds/$t" "regressions/$t" -- \
        -max_total_time="$secs" -timeout=1 -rss_limit_mb=2048 -print_final_stats=1) >"$log" 2>&1; then
    result=ok
  else
    result="FOUND A PROBLEM (input in fuzz/artifacts/$t/; log $log)"
    status=1
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo "?")
  rate=$(grep -o 'exec/s: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -Eo 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1 || echo "cov: ?")
  corpus=$(find "fuzz/corpus/$t" -type f | wc -l)
  summary+=("$(printf '%-9s %-8s executions %-10s %6s exec/s  %s  corpus %s' "$t" "$result" "$execs" "$rate" "$cov" "$corpus")")
  echo "${summary[-1]}"
done
echo "== fuzz summary ($secs s per target)"
printf '%s\n' "${summary[@]}"
exit $status
