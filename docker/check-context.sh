#!/usr/bin/env bash
# Lists the files the classic builder (and docker-compose 1.x) sends as the build context of the
# images of docker/ under the root .dockerignore, without building them: a FROM-scratch image that
# copies the context, exported and listed, then removed. Needs a Docker engine, pulls nothing.
# Run from anywhere:   docker/check-context.sh | less
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
printf 'FROM scratch\nCOPY . /ctx/\n' >"$tmp/Dockerfile"
tag="gridsim-context-check:$$"
DOCKER_BUILDKIT=0 docker build -q -f "$tmp/Dockerfile" -t "$tag" "$root" >/dev/null 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
cid="$(docker create "$tag" /none)"
docker export "$cid" | tar -t | sed -n 's|^ctx/||p' | grep -v -e '/$' -e '^$' | sort
docker rm "$cid" >/dev/null
docker rmi "$tag" >/dev/null
