# gridsim-server and two DDPG training jobs against it over the compose network (different seeds
# and rewards), their outputs on the host. From the repository root:
#
#   mkdir -p docker/runs                                # the outputs: docker/runs/ddpg-ieee9-*
#   export GRIDSIM_UID=$(id -u) GRIDSIM_GID=$(id -g)   # the containers run as you (default 1000:1000)
#   docker compose -f docker/compose.yaml build server && docker compose -f docker/compose.yaml build
#   docker compose -f docker/compose.yaml up -d
#   docker wait $(docker compose -f docker/compose.yaml ps -q trainer-deviation trainer-history)
#   docker compose -f docker/compose.yaml down
#
# (docker-compose 1.x: `docker-compose` for `docker compose`.) The trainer image copies the
# server's binary from the gridsim-server image, hence the server is built first. `docker wait`
# prints the trainers' exit codes once both are done; `logs -f trainer-deviation trainer-history`
# follows them. `up --exit-code-from trainer-deviation` would stop everything when that one trainer
# ends, the other with it. The same as one-off jobs:
#
#   docker compose -f docker/compose.yaml up -d server
#   docker compose -f docker/compose.yaml run --rm trainer-deviation --episodes 50   # other arguments
#   docker compose -f docker/compose.yaml run --rm --entrypoint gridsim-eval trainer-deviation \
#     --target server:50051 --checkpoint /runs/ddpg-ieee9-deviation-s1/actor.pt --out /runs/eval
#
# On a machine without a registry, docker/build.sh builds the images on the local base
# (docker/base/build.sh) instead; then `up` as above (it finds the images by name).
#
# Knobs (environment): GRIDSIM_EPISODES (per trainer, default 300), GRIDSIM_RUNS (the host folder
# of the outputs, default docker/runs), GRIDSIM_PORT (the host port of the server, on loopback,
# default 50051), GRIDSIM_UID/GRIDSIM_GID, GRIDSIM_BASE/GRIDSIM_PYTHON_BASE (base images of the builds).
#
# The server is published on the host's loopback only (127.0.0.1:${GRIDSIM_PORT:-50051}), so
# gridsim-train/gridsim-eval on the host reach it with --target 127.0.0.1:50051 and nothing beyond
# this machine does. Serving other machines: bind another address, with TLS and a token (below).
# Its health (grpc.health.v1, `gridsim health` in the image's HEALTHCHECK) gates the trainers'
# start (depends_on: service_healthy); `docker stop`/`down` sends SIGTERM and it exits within
# --shutdown-grace (5 s) of it, inside the 10 s stop timeout.
#
# Outputs: the trainers run as GRIDSIM_UID:GRIDSIM_GID, so docker/runs/ and what they write there
# are yours. docker/runs must exist (mkdir above): the volume is in the long syntax, with which
# Compose does not create a missing source (the short `./runs:/runs` has the daemon create it,
# owned by root, where the container user cannot write) but stops with "bind source path does not
# exist".
#
# TLS with a private key only you may read (chmod 600, owned by you): the server also runs as
# GRIDSIM_UID:GRIDSIM_GID, so it reads the key. Add to the server service
#     volumes: ["./certs:/certs:ro"]
#     environment: [GRIDSIM_AUTH_TOKEN]
#     command: ["--max-sessions", "64", "--shutdown-grace", "5", "--tls-cert", "/certs/server.pem", "--tls-key", "/certs/server.key"]
#     healthcheck: {disable: true}      # `gridsim health` speaks plaintext gRPC
# (or keep the image's own user, `user: "10001"`, and make the key group-readable, chmod 640,
# by a group given with `group_add: ["<its GID>"]`). The trainer has no TLS option: TLS is for
# clients beyond this machine.
#
# `docker compose -f docker/compose.yaml config` checks this file.

x-trainer: &trainer
  build:
    context: ..
    dockerfile: docker/trainer.Dockerfile
    args:
      BASE: ${GRIDSIM_PYTHON_BASE:-python:3.11-slim}
  image: gridsim-trainer
  # docker-init as PID 1: SIGTERM (docker stop, compose down) ends Python at once, not after 10 s.
  init: true
  user: "${GRIDSIM_UID:-1000}:${GRIDSIM_GID:-1000}"
  depends_on:
    server:
      condition: service_healthy
  volumes:
    - type: bind
      source: ${GRIDSIM_RUNS:-./runs}
      target: /runs

services:
  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        BASE: ${GRIDSIM_BASE:-debian:bookworm-slim}
    image: gridsim-server
    user: "${GRIDSIM_UID:-1000}:${GRIDSIM_GID:-1000}"
    # The embedded IEEE 9-bus case; for others mount a folder of case folders and add
    # "--case-dir", "/cases" (volumes: ["/path/to/cases:/cases:ro"]).
    command: ["--max-sessions", "64", "--shutdown-grace", "5"]
    ports:
      - "127.0.0.1:${GRIDSIM_PORT:-50051}:50051"
    stop_grace_period: 10s

  trainer-deviation:
    <<: *trainer
    command: ["--target", "server:50051", "--wait-for-server", "60", "--reward", "deviation", "--seed", "1",
              "--episodes", "${GRIDSIM_EPISODES:-300}", "--out", "/runs/ddpg-ieee9-deviation-s1", "--no-progress"]

  trainer-history:
    <<: *trainer
    command: ["--target", "server:50051", "--wait-for-server", "60", "--reward", "history", "--seed", "2",
              "--episodes", "${GRIDSIM_EPISODES:-300}", "--out", "/runs/ddpg-ieee9-history-s2", "--no-progress"]
