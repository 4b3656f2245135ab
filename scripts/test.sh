#!/usr/bin/env bash
# Runs every test of the project, in phases, each announced by a line "== phase: NAME" and closed
# by "== phase: NAME (N s)" (cargo's and pytest's own output in between):
#   1. rust build: compiles the workspace in the dev profile (optimised, no LTO; the release
#      profile's fat LTO is for the shipped binaries only): the unit tests, the cross-component
#      tests in tests/, the benches in test mode, and the gridsim and gridsim-server binaries
#      the tests start;
#   2. rust tests: runs them (the cross-component tests start the real binaries; the benches run
#      once each, as a smoke test);
#   3. python env: installs (or reuses) the client's venv at .venv (client-py/scripts/install.sh),
#      and Debian's chromium for the dashboard's browser test (scripts/ensure-chromium.sh);
#   4. python tests: pytest on client-py/tests against target/debug/gridsim-server, which phase 1
#      built (the fixture's cargo build is then a no-op).
# Reference data is read from ../shared (override with GRIDSIM_SHARED_DIR /
# GRIDSIM_ACTIVSG2000_DIR); under CI=true missing data is a failure.
set -euo pipefail
cd "$(dirname "$0")/.."

start=$SECONDS
summary=()
phase() {
  local name=$1
  shift
  local t0=$SECONDS
  echo "== phase: $name"
  if "$@"; then
    summary+=("== phase: $name ($((SECONDS - t0)) s)")
    echo "${summary[-1]}"
  else
    local rc=$?
    echo "== phase: $name FAILED with exit code $rc ($((SECONDS - t0)) s)"
    exit "$rc"
  fi
}

phase "rust build" cargo test --workspace --all-targets --no-run
phase "rust tests" cargo test --workspace --all-targets
phase "python env" client-py/scripts/install.sh
phase "chromium" scripts/ensure-chromium.sh   # headless Chromium for the dashboard's browser test
phase "python tests" .venv/bin/python -m pytest -q --durations=10 client-py/tests
printf '%s\n' "${summary[@]}"
echo "== all tests passed ($((SECONDS - start)) s)"
