#!/usr/bin/env bash
# Installs headless Chromium (Debian's `chromium` package) for the dashboard's browser test
# (client-py/tests/test_dashboard.py) when no Chromium is on PATH. Needs apt-get and root (or
# password-less sudo); elsewhere it says so and the test is skipped (under CI=true it fails).
set -euo pipefail
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then exit 0; fi
done
if ! command -v apt-get >/dev/null 2>&1; then
  echo "ensure-chromium.sh: no Chromium and no apt-get: install Chromium to run the dashboard's browser test" >&2
  exit 0
fi
sudo=()
if [ "$(id -u)" -ne 0 ]; then
  if sudo -n true 2>/dev/null; then sudo=(sudo -n); else
    echo "ensure-chromium.sh: no Chromium, and installing it needs root: sudo apt-get install chromium" >&2
    exit 0
  fi
fi
echo "ensure-chromium.sh: installing Debian's chromium package (for the dashboard's browser test)"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq chromium >/dev/null
chromium --version
