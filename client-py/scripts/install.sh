#!/usr/bin/env bash
# Creates (or reuses) a virtual environment and installs gridsim-client into it, editable, with
# the test tools: client-py/scripts/install.sh [VENV]   (default VENV: <repo>/.venv)
#
# torch: PyPI's Linux wheel is the CUDA build. Its libtorch links the CUDA libraries (libcudart,
# cuBLAS, cuDNN, NCCL, ...), so `pip install --no-deps torch` does not import on a CPU-only
# machine; the nvidia-* wheels are needed even there. This script therefore installs torch with
# its dependencies from the registry, once: a venv where torch imports is reused as it is.
# Set TORCH_INDEX_URL to a CPU-only wheel index (PyTorch publishes one) where it can be reached to
# get a ~10x smaller install. GRIDSIM_EXTRAS chooses the extras (default "dev,sb3,ray,tensorboard":
# pytest, grpcio-tools, prometheus-client, pyinstrument, stable-baselines3, Ray (for gridsim-train --ray and its
# tests; ~250 MB) and tensorboard (gridsim-train --tensorboard); "rllib" adds RLlib for
# examples/rllib_sac.py, which pins gymnasium to its own version).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"          # client-py/
repo="$(cd "$here/.." && pwd)"
venv="${1:-${GRIDSIM_VENV:-$repo/.venv}}"
python="${PYTHON:-python3}"
extras="${GRIDSIM_EXTRAS:-dev,sb3,ray,tensorboard}"
t0=$(date +%s)

if [ ! -x "$venv/bin/python" ]; then
  echo "install.sh: creating $venv"
  "$python" -m venv "$venv"
else
  echo "install.sh: reusing $venv"
fi
py="$venv/bin/python"
pip=("$py" -m pip --disable-pip-version-check)

if "$py" -c "import torch" >/dev/null 2>&1; then
  echo "install.sh: torch $("$py" -c 'import torch; print(torch.__version__)') already installed"
elif [ -n "${TORCH_INDEX_URL:-}" ]; then
  "${pip[@]}" install -q --index-url "$TORCH_INDEX_URL" torch
else
  echo "install.sh: installing torch from the registry (the CUDA build with its nvidia-* wheels: a few GB, once)"
  "${pip[@]}" install -q torch
fi

# The package, editable, with its other dependencies (already-satisfied ones are skipped).
"${pip[@]}" install -q -e "$here[$extras]"
"$py" -c "import gridsim_client, torch; print('install.sh: gridsim_client', gridsim_client.__version__, '| torch', torch.__version__)"
echo "install.sh: done in $(( $(date +%s) - t0 )) s; venv size $(du -sh "$venv" 2>/dev/null | cut -f1)"
