# A Ray cluster across containers: a head that is the DDPG learner (gridsim-train --ray) and two
# Ray worker containers, each hosting the environment actors ("env runners") with their own
# gridsim-server (started by each runner on its node, on loopback). From the repository root,
# with the images built (docker/build.sh here, or the two `build` commands of compose.yaml):
#
#   mkdir -p docker/runs
#   export GRIDSIM_UID=$(id -u) GRIDSIM_GID=$(id -g)
#   export GRIDSIM_RAY_TOKEN=$(python3 -c 'import secrets; print(secrets.token_hex(32))')   # Ray's auth token
#   docker compose -f docker/compose.ray.yaml up -d
#   docker compose -f docker/compose.ray.yaml logs -f ray-head     # the learner's log
#   docker compose -f docker/compose.ray.yaml down
#
# The head runs Ray's GCS with no CPUs of its own (--num-cpus 0), so the runners (1 CPU each,
# spread over the nodes) land on the workers; it waits for both workers to join, then trains.
# Each worker offers 2 CPUs: when one worker container dies (`docker kill`), Ray restarts its
# runner (--max-restarts) on the other, with a new server there, and runs the lost collection
# again; the learner logs "worker K died ... restarted by Ray (... on <the other node>)", the run
# finishes there and train_summary.json lists the restart ("worker_restarts", with the nodes).
# With --max-restarts 0 the runner is dropped instead and its episodes go to the other
# ("workers_lost"). The head notices a dead node within ~5 s (the RAY_health_check_* settings).
#
# Knobs (environment): GRIDSIM_RAY_EPISODES (default 300), GRIDSIM_RUNS (outputs, default
# docker/runs; the run writes ddpg-ieee9-ray/), GRIDSIM_UID/GRIDSIM_GID.
# Ray's object store lives in /dev/shm: shm_size gives it room (Docker's default is 64 MB).

x-ray-env: &ray-env
  # Ray's token authentication: every node of the cluster (and the learner) holds the same token.
  # (Empty: `ray start` stops, saying that no token was found.)
  RAY_AUTH_TOKEN: ${GRIDSIM_RAY_TOKEN:-}
  RAY_USAGE_STATS_ENABLED: "0"
  # A busy 2-core machine: give Ray's agents time to register (as client-py/tests/test_ray.py).
  RAY_agent_register_timeout_ms: "120000"
  RAY_raylet_start_wait_time_s: "120"

x-ray-node: &ray-node
  image: gridsim-trainer
  # docker-init as PID 1: SIGTERM (docker stop, compose down) ends Python at once, not after 10 s.
  init: true
  user: "${GRIDSIM_UID:-1000}:${GRIDSIM_GID:-1000}"
  shm_size: 256m
  entrypoint: ["bash", "-c"]
  environment: *ray-env

services:
  ray-head:
    <<: *ray-node
    environment:
      <<: *ray-env
      # The GCS checks each node every second and declares it dead after 3 missed checks.
      RAY_health_check_initial_delay_ms: "1000"
      RAY_health_check_period_ms: "1000"
      RAY_health_check_timeout_ms: "1000"
      RAY_health_check_failure_threshold: "3"
      GRIDSIM_RAY_NODES: "3"
    volumes:
      - type: bind
        source: ${GRIDSIM_RUNS:-./runs}
        target: /runs
    command:
      - |
        set -e
        [ -n "$$RAY_AUTH_TOKEN" ] || { echo "ray-head: export GRIDSIM_RAY_TOKEN (Ray's auth token), e.g. python3 -c 'import secrets; print(secrets.token_hex(32))'" >&2; exit 2; }
        ray start --head --port 6379 --num-cpus 0 --include-dashboard false --object-store-memory 100000000 --disable-usage-stats
        # Both workers in the cluster before the runners are placed (SPREAD: one per worker).
        python - <<'PY'
        import os, time, ray
        ray.init(address="auto", logging_level="warning")
        want, t0 = int(os.environ["GRIDSIM_RAY_NODES"]), time.time()
        while (alive := sum(n["Alive"] for n in ray.nodes())) < want:
            if time.time() - t0 > 300:
                raise SystemExit(f"only {alive} of {want} Ray nodes joined in 300 s")
            time.sleep(1)
        print(f"ray-head: {alive} Ray nodes up after {time.time() - t0:.0f} s", flush=True)
        PY
        exec gridsim-train --ray auto --workers 2 --num-envs 1 --max-restarts 3 --seed 5 \
          --episodes ${GRIDSIM_RAY_EPISODES:-300} --out /runs/ddpg-ieee9-ray --no-progress

  ray-worker-1:
    <<: *ray-node
    depends_on: [ray-head]
    command: ["exec ray start --address ray-head:6379 --num-cpus 2 --object-store-memory 100000000 --disable-usage-stats --block"]

  ray-worker-2:
    <<: *ray-node
    depends_on: [ray-head]
    command: ["exec ray start --address ray-head:6379 --num-cpus 2 --object-store-memory 100000000 --disable-usage-stats --block"]
