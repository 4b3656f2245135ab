#!/usr/bin/env bash
# Builds every image of docker/ on a machine whose Docker engine cannot pull from a registry,
# with one command (from anywhere):   docker/build.sh
#   1. the local Debian bookworm base images (docker/base/build.sh; reused when present);
#   2. gridsim-server and gridsim with cargo on the host (bookworm, like the base: the binaries
#      need glibc and libgcc only), stripped into docker/bin/; profile GRIDSIM_PROFILE (default
#      dev: the workspace's optimised dev profile, incremental; "release" is the shipped build,
#      fat LTO, ~30 min on 2 cores);
#   3. the trainer's wheelhouse: `pip download` of docker/trainer-requirements.txt (and hatchling,
#      which builds gridsim-client, and uv) into GRIDSIM_WHEELHOUSE (default
#      ~/.cache/gridsim/wheelhouse: outside the checkout, so fresh clones on the machine share it;
#      downloaded again only when the list changes);
#   4. gridsim-server (docker/Dockerfile, --target server-prebuilt) on gridsim/base:bookworm and
#      gridsim-trainer (docker/trainer.Dockerfile) on gridsim/python:bookworm, with the classic
#      builder; the trainer's pip installs from the wheelhouse, served on the host's loopback for
#      the build (--network host, --no-index), so the wheels never enter the build context or a layer.
# Prints the time of each step and the images' sizes. Machines that pull public images need none
# of this: `docker compose -f docker/compose.yaml build server && docker compose -f docker/compose.yaml build`.
# Environment: GRIDSIM_PYTHON (the host's Python 3.11 for `pip download`; default the repo's
# .venv, else python3), GRIDSIM_PROFILE, GRIDSIM_SERVER_IMAGE / GRIDSIM_TRAINER_IMAGE (the tags).
set -euo pipefail
cd "$(dirname "$0")/.."
server_image="${GRIDSIM_SERVER_IMAGE:-gridsim-server}"
trainer_image="${GRIDSIM_TRAINER_IMAGE:-gridsim-trainer}"
profile="${GRIDSIM_PROFILE:-dev}"
export DOCKER_BUILDKIT=0   # the classic builder: what docker-compose 1.x uses, and no buildx here
mkdir -p target docker/bin
t_all=$SECONDS
log=target/docker-build.log
# A build's output goes to $log, shown when it fails (the classic builder's deprecation notice aside).
build() { docker build "$@" >"$log" 2>&1 || { cat "$log" >&2; echo "build.sh: docker build $* failed" >&2; exit 1; }; }
step() { echo "build.sh: $1 ($(($SECONDS - t_step)) s)"; t_step=$SECONDS; }
t_step=$SECONDS

docker/base/build.sh >/dev/null
step "base images"

case "$profile" in dev) dir=debug ;; *) dir="$profile" ;; esac
if [ "$profile" = dev ]; then
  # As client-py/tests/conftest.py: built the way `cargo test` builds them (its features), so that
  # after scripts/test.sh's Rust phases this is a no-op (a `cargo build` would recompile crates).
  cargo test -q -p gridsim --no-run --test integration >target/docker-cargo.log 2>&1 || { cat target/docker-cargo.log >&2; exit 1; }
else
  cargo build -q --profile "$profile" -p gridsim --bin gridsim-server --bin gridsim
fi
for b in gridsim-server gridsim; do
  strip --strip-debug -o "docker/bin/$b.tmp" "target/$dir/$b"
  mv "docker/bin/$b.tmp" "docker/bin/$b"
done
# What the runtime stage must provide: only libc and libgcc (both in every Debian image).
for b in gridsim-server gridsim; do
  # (Captured, not piped into grep -q: under pipefail an early-exiting grep fails the pipeline.)
  others=$(ldd "docker/bin/$b" | grep -v -E 'linux-vdso|ld-linux|lib(c|m|gcc_s)\.so' || true)
  if [ -n "$others" ]; then
    echo "build.sh: $b needs libraries the base may lack:" >&2
    ldd "docker/bin/$b" >&2
    exit 1
  fi
done
step "binaries (cargo, profile $profile)"

py="${GRIDSIM_PYTHON:-}"
[ -n "$py" ] || { [ -x .venv/bin/python ] && py=.venv/bin/python || py=python3; }
wheels="${GRIDSIM_WHEELHOUSE:-${XDG_CACHE_HOME:-$HOME/.cache}/gridsim/wheelhouse}"
mkdir -p "$wheels"
# Downloaded again (pip resolves against PyPI) only when the list changed since the last download.
want="$(cat docker/trainer-requirements.txt; echo "hatchling uv; $("$py" -V)")"
if [ "$want" != "$(cat "$wheels/.requirements" 2>/dev/null)" ]; then
  "$py" -m pip download -q --disable-pip-version-check --only-binary=:all: -d "$wheels" \
    -r docker/trainer-requirements.txt hatchling uv
  printf '%s' "$want" >"$wheels/.requirements"
fi
step "wheelhouse $wheels ($(du -sh "$wheels" | cut -f1))"

build -f docker/Dockerfile --target server-prebuilt --build-arg BASE=gridsim/base:bookworm -t "$server_image" .
step "image $server_image"

# The wheelhouse over HTTP on the host's loopback, for the trainer's build only.
port="${GRIDSIM_WHEELHOUSE_PORT:-38551}"   # fixed: PIP_ARGS is part of the layer cache key
"$py" -m http.server --bind 127.0.0.1 --directory "$wheels" "$port" >/dev/null 2>&1 &
http_pid=$!
trap 'kill "$http_pid" 2>/dev/null || true' EXIT
for _ in $(seq 50); do "$py" -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$port/')" 2>/dev/null && break; sleep 0.1; done
kill -0 "$http_pid" 2>/dev/null || { echo "build.sh: cannot serve the wheelhouse on 127.0.0.1:$port (GRIDSIM_WHEELHOUSE_PORT picks another)" >&2; exit 1; }
build --network host --shm-size 6g -f docker/trainer.Dockerfile \
  --build-arg BASE=gridsim/python:bookworm --build-arg SERVER_IMAGE="$server_image" \
  --build-arg PIP_ARGS="--no-index --find-links http://127.0.0.1:$port/" --build-arg UV_CACHE_DIR=/dev/shm/uv \
  -t "$trainer_image" .
kill "$http_pid" 2>/dev/null || true
step "image $trainer_image"

docker image ls --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep -E "^($server_image|$trainer_image|gridsim/)" || true
echo "build.sh: all images in $((SECONDS - t_all)) s"
