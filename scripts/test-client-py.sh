#!/usr/bin/env bash
# The Python client's tests: installs (or reuses) the venv at .venv with client-py/scripts/install.sh,
# installs headless Chromium when missing (scripts/ensure-chromium.sh), then runs pytest on
# client-py/tests (the fixture builds and starts target/debug/gridsim-server).
set -euo pipefail
cd "$(dirname "$0")/.."
client-py/scripts/install.sh
scripts/ensure-chromium.sh   # headless Chromium for the dashboard's browser test
.venv/bin/python -m pytest -q client-py/tests "$@"
