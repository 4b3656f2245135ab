#!/usr/bin/env bash
# Builds the local Debian bookworm base images from Debian's packages only, for machines whose
# Docker engine cannot pull from a registry:
#   gridsim/base:bookworm    debootstrap --variant=minbase of bookworm from this machine's configured
#                            apt source into a temporary root, then `docker import` (the stand-in for
#                            debian:bookworm-slim)
#   gridsim/python:bookworm  that image plus Debian's python3 and python3-venv (the stand-in for
#                            python:3.11-slim; bookworm's Python is 3.11)
# Idempotent: an image already present is reused (FORCE=1 rebuilds both).
# Usage: docker/base/build.sh            (as root, or with sudo: debootstrap needs it)
# Environment: GRIDSIM_BASE_TAG, GRIDSIM_PYTHON_TAG (the tags), DEBIAN_MIRROR (default: the first
# bookworm source in /etc/apt, else http://deb.debian.org/debian).
set -euo pipefail
base_tag="${GRIDSIM_BASE_TAG:-gridsim/base:bookworm}"
python_tag="${GRIDSIM_PYTHON_TAG:-gridsim/python:bookworm}"
suite=bookworm
t0=$SECONDS

have() { docker image inspect "$1" >/dev/null 2>&1; }

mirror() {
  if [ -n "${DEBIAN_MIRROR:-}" ]; then echo "$DEBIAN_MIRROR"; return; fi
  local m
  # deb822 sources (URIs: ... / Suites: bookworm ...) and one-line ones (deb URI bookworm main).
  m="$(cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '
        /^URIs:/ {u=$2} /^Suites:/ && / bookworm( |$)/ && u ~ /debian\/?$/ {print u; exit}')"
  [ -n "$m" ] || m="$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null | awk '
        $1=="deb" && $3=="bookworm" {print ($2 ~ /^\[/ ? $3 : $2); exit}')"
  echo "${m:-http://deb.debian.org/debian}"
}

if [ "${FORCE:-0}" = 1 ]; then docker rmi "$python_tag" "$base_tag" >/dev/null 2>&1 || true; fi

if have "$base_tag"; then
  echo "base/build.sh: $base_tag present, reused"
else
  [ "$(id -u)" = 0 ] || { echo "base/build.sh: debootstrap needs root (run it with sudo)" >&2; exit 1; }
  # A fresh machine has no debootstrap: Debian's package (the machine's own apt source).
  if ! command -v debootstrap >/dev/null; then
    command -v apt-get >/dev/null || { echo "base/build.sh: needs debootstrap (no apt-get to install it)" >&2; exit 1; }
    echo "base/build.sh: installing Debian's debootstrap package"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null
  fi
  url="$(mirror)"
  root="$(mktemp -d /var/tmp/gridsim-base.XXXXXX)"
  trap 'rm -rf "$root"' EXIT
  echo "base/build.sh: debootstrap $suite (minbase) from $url into $root"
  debootstrap --variant=minbase "$suite" "$root" "$url" >"$root.log" 2>&1 || { tail -n 30 "$root.log" >&2; exit 1; }
  rm -f "$root.log"
  # As the official slim image: no apt lists or caches, no man pages, translations or docs beyond
  # the copyrights, now or in packages installed later (dpkg's path-exclude).
  rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin "$root"/var/cache/apt/archives/*.deb \
         "$root"/usr/share/man/* "$root"/usr/share/info/* "$root"/var/log/*.log "$root"/tmp/* "$root"/root/.bash_history \
         "$root"/var/cache/debconf/*-old
  find "$root/usr/share/doc" -mindepth 2 ! -name copyright -delete 2>/dev/null || true
  find "$root/usr/share/locale" -mindepth 1 -maxdepth 1 ! -name locale.alias -exec rm -rf {} + 2>/dev/null || true
  echo "deb $url $suite main" >"$root/etc/apt/sources.list"
  printf '%s\n' 'path-exclude /usr/share/man/*' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
    'path-exclude /usr/share/info/*' 'path-exclude /usr/share/locale/*' 'path-include /usr/share/locale/locale.alias' \
    >"$root/etc/dpkg/dpkg.cfg.d/docker-slim"
  tar --numeric-owner --xattrs -C "$root" -c . |
    docker import --change 'CMD ["bash"]' --change 'ENV LANG=C.UTF-8' \
      --message "debootstrap --variant=minbase $suite $url" - "$base_tag" >/dev/null
  rm -rf "$root"
  trap - EXIT
  echo "base/build.sh: imported $base_tag"
fi

if have "$python_tag"; then
  echo "base/build.sh: $python_tag present, reused"
else
  # apt inside the build, on the host's network (the mirror is the host's).
  log="$(mktemp)"
  trap 'rm -f "$log"' EXIT
  printf 'FROM %s\nRUN apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends python3 python3-venv \\\n && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin\n' "$base_tag" |
    DOCKER_BUILDKIT=0 docker build --network host -t "$python_tag" - >"$log" 2>&1 || { cat "$log" >&2; exit 1; }
  rm -f "$log"
  echo "base/build.sh: built $python_tag"
fi
docker image ls --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep -F -e "$base_tag" -e "$python_tag"
echo "base/build.sh: done in $((SECONDS - t0)) s"
