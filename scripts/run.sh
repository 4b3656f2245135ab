#!/usr/bin/env bash
# The main job on a fresh machine: builds gridsim, installs the Python client, starts
# gridsim-server on the embedded IEEE 9-bus case, trains the DDPG voltage-control agent against it
# (the study's settings), then evaluates it on the +90 Mvar test step with and without the agent.
#
#   scripts/run.sh                 # 2000 episodes (the study's count), outputs in runs/ieee9-ddpg/
#   EPISODES=300 scripts/run.sh    # a shorter run
set -euo pipefail
cd "$(dirname "$0")/.."
episodes="${EPISODES:-2000}"
out="${OUT:-runs/ieee9-ddpg}"
port="${PORT:-50051}"

cargo build --release -p gridsim --bin gridsim --bin gridsim-server
client-py/scripts/install.sh

./target/release/gridsim-server --listen "127.0.0.1:$port" &
server=$!
trap 'kill $server 2>/dev/null; wait $server 2>/dev/null || true' EXIT

.venv/bin/gridsim-train --target "127.0.0.1:$port" --wait-for-server 30 --case ieee9 --reward deviation \
  --episodes "$episodes" --out "$out"
.venv/bin/gridsim-eval --target "127.0.0.1:$port" --case ieee9 --checkpoint "$out/actor.pt" --disturbance test90 --out "$out/eval"
echo "run.sh: training and evaluation written to $out/"
