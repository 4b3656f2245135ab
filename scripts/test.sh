#!/usr/bin/env bash
# Runs every test of the project, in phases, each closed by a line "== phase: NAME (N s)"
# (cargo's and pytest's own output in between):
#   1. python env + chromium, in the background from the start (they download and unpack; the
#      Rust build needs the cores): installs (or reuses) the client's venv at .venv
#      (client-py/scripts/install.sh) and Debian's chromium for the dashboard's browser test
#      (scripts/ensure-chromium.sh); their output goes to target/test-logs/ and is shown when
#      they fail;
#   2. rust build: compiles the workspace in the dev profile (optimised, no LTO, no debug info
#      for dependencies; the release profile's fat LTO is for the shipped binaries only): the unit
#      tests, the cross-component tests in tests/, the benches in test mode, and the gridsim and
#      gridsim-server binaries the tests start;
#   3. rust tests: runs them (the cross-component tests start the real binaries; the benches run
#      once each, as a smoke test);
#   4. python tests: pytest on client-py/tests against target/debug/gridsim-server, which phase 2
#      built (the fixture's cargo build is then a no-op);
#   5. docker: scripts/test-docker.sh (builds the images, runs docker/compose.yaml and
#      docker/compose.ray.yaml with short runs, cleans up) when a Docker engine answers
#      (`docker info`) and Compose is there; otherwise the line "== phase: docker skipped: WHY".
#      SKIP_DOCKER=1 skips it too.
# Reference data is read from ../shared (override with GRIDSIM_SHARED_DIR /
# GRIDSIM_ACTIVSG2000_DIR); under CI=true missing data is a failure.
# Measured from a fresh clone on an idle 2-core machine: see README.md ("Tests").
set -euo pipefail
cd "$(dirname "$0")/.."

start=$SECONDS
summary=()
say() { summary+=("$1"); echo "$1"; }
phase() {
  local name=$1
  shift
  local t0=$SECONDS
  echo "== phase: $name"
  if "$@"; then
    say "== phase: $name ($((SECONDS - t0)) s)"
  else
    local rc=$?
    echo "== phase: $name FAILED with exit code $rc ($((SECONDS - t0)) s)"
    exit "$rc"
  fi
}

# Phase 1 in the background: its exit code and time land in target/test-logs/python-env.rc.
logs=target/test-logs
mkdir -p "$logs"
rm -f "$logs/python-env.rc"
(
  t0=$SECONDS
  rc=0
  { client-py/scripts/install.sh && scripts/ensure-chromium.sh; } >"$logs/python-env.log" 2>&1 || rc=$?
  echo "$rc $((SECONDS - t0))" >"$logs/python-env.rc"
) &
env_job=$!
echo "== phase: python env + chromium (in the background; log: $logs/python-env.log)"

# A fresh clone (CI) compiles gridsim once: incremental compilation's bookkeeping only slows that
# down. Elsewhere cargo's default (incremental for the workspace) keeps edit-and-test fast.
if [ "${CI:-}" = true ]; then export CARGO_INCREMENTAL=0; fi
phase "rust build" cargo test --workspace --all-targets --no-run
phase "rust tests" cargo test --workspace --all-targets

# The tree is rustfmt-clean (rustfmt.toml) and clippy-clean with -D warnings (the workspace's
# [workspace.lints] say what is allowed on purpose). Both come with rustup's default profile.
lint() {
  if ! cargo fmt --version >/dev/null 2>&1 || ! cargo clippy --version >/dev/null 2>&1; then
    echo "rustfmt or clippy is not installed (rustup component add rustfmt clippy): not checked"
    return 0
  fi
  cargo fmt --all --check && cargo clippy --workspace --all-targets --quiet -- -D warnings
}
phase "rust lint (rustfmt --check, clippy -D warnings)" lint

t0=$SECONDS
wait "$env_job" || true
read -r env_rc env_s <"$logs/python-env.rc"
if [ "$env_rc" -ne 0 ]; then
  cat "$logs/python-env.log"
  echo "== phase: python env + chromium FAILED with exit code $env_rc ($env_s s)"
  exit "$env_rc"
fi
tail -n 3 "$logs/python-env.log"
say "== phase: python env + chromium ($env_s s in the background; waited $((SECONDS - t0)) s for it here)"

phase "python tests" .venv/bin/python -m pytest -q --durations=10 client-py/tests

docker_skip=""
if [ "${SKIP_DOCKER:-0}" = 1 ]; then docker_skip="SKIP_DOCKER=1"
elif ! command -v docker >/dev/null 2>&1; then docker_skip="no docker command"
elif ! docker info >/dev/null 2>&1; then docker_skip="no Docker engine answers (docker info)"
elif ! docker compose version >/dev/null 2>&1 && ! docker-compose version >/dev/null 2>&1; then docker_skip="no Docker Compose (docker compose, docker-compose)"
fi
if [ -n "$docker_skip" ]; then
  say "== phase: docker skipped: $docker_skip"
else
  phase "docker" scripts/test-docker.sh
fi
printf '%s\n' "${summary[@]}"
echo "== all tests passed ($((SECONDS - start)) s)"
