# gridsim-server and a DDPG trainer against it. From the repository root:
#
#   mkdir -p docker/runs                                # the trainer's outputs (docker/runs/ddpg-ieee9)
#   export GRIDSIM_UID=$(id -u) GRIDSIM_GID=$(id -g)   # both containers run as you (default 1000:1000)
#   docker compose -f docker/compose.yaml up --build --exit-code-from trainer
#
# --exit-code-from trainer (it implies --abort-on-container-exit) stops the server once the
# training ends and exits with the trainer's status; a plain `up` keeps following the server after
# the trainer is done. The same as separate steps:
#
#   docker compose -f docker/compose.yaml up -d --build server
#   docker compose -f docker/compose.yaml run --rm trainer              # or other gridsim-train arguments
#   docker compose -f docker/compose.yaml run --rm --entrypoint gridsim-eval trainer \
#     --target server:50051 --checkpoint /runs/ddpg-ieee9/actor.pt --out /runs/ddpg-ieee9/eval
#   docker compose -f docker/compose.yaml down
#
# The server is published on the host's loopback only (127.0.0.1:${GRIDSIM_PORT:-50051}), so
# gridsim-train/gridsim-eval on the host reach it with --target 127.0.0.1:50051 and nothing beyond
# this machine does. Serving other machines: bind another address, with TLS and a token (below).
#
# Outputs: the trainer runs as GRIDSIM_UID:GRIDSIM_GID, so docker/runs/ and what it writes there
# are yours. docker/runs must exist (mkdir above): the volume is in the long syntax, with which
# Compose does not create a missing source (the short `./runs:/runs` has the daemon create it,
# owned by root, where the container user cannot write) but stops with "bind source path does not
# exist".
#
# TLS with a private key only you may read (chmod 600, owned by you): the server also runs as
# GRIDSIM_UID:GRIDSIM_GID, so it reads the key. Add to the server service
#     volumes: ["./certs:/certs:ro"]
#     environment: [GRIDSIM_AUTH_TOKEN]
#     command: ["--max-sessions", "64", "--tls-cert", "/certs/server.pem", "--tls-key", "/certs/server.key"]
# (or keep the image's own user, `user: "10001"`, and make the key group-readable, chmod 640,
# by a group given with `group_add: ["<its GID>"]`). The trainer has no TLS option: TLS is for
# clients beyond this machine.
#
# The server image is docker/Dockerfile (its entrypoint runs `gridsim-server --listen
# 0.0.0.0:50051`; the command below only adds flags). These images are not built in the
# development sessions (see docker/README.md); `docker compose -f docker/compose.yaml config`
# checks this file.
services:
  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: gridsim-server
    user: "${GRIDSIM_UID:-1000}:${GRIDSIM_GID:-1000}"
    command: ["--max-sessions", "64"]
    ports:
      - "127.0.0.1:${GRIDSIM_PORT:-50051}:50051"

  trainer:
    build:
      context: ..
      dockerfile: docker/trainer.Dockerfile
    image: gridsim-trainer
    user: "${GRIDSIM_UID:-1000}:${GRIDSIM_GID:-1000}"
    depends_on:
      - server
    command: ["--target", "server:50051", "--wait-for-server", "60", "--episodes", "300", "--out", "/runs/ddpg-ieee9", "--no-progress"]
    volumes:
      - type: bind
        source: ./runs
        target: /runs
