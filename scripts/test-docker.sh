#!/usr/bin/env bash
# The container workflow, built and run for real (needs a Docker engine with Compose; pulls nothing):
#   1. builds every image (docker/build.sh: the local base images, reused when present; the host-
#      built binaries; the trainer's wheelhouse; gridsim-server and gridsim-trainer);
#   2. checks the server image: unprivileged user, HEALTHCHECK through `gridsim health`, a
#      --case-dir on a mounted folder;
#   3. docker/compose.yaml: one server and two trainers (different seeds and rewards) over the
#      compose network, writing to a host folder; checks their outputs (actor.pt, returns.csv,
#      train_summary.json, reward.png), the server's health (in the container and from the host),
#      gridsim-eval on one actor, then a SIGTERM stop of the server with a trainer connected:
#      exit 0 within 10 s;
#   4. docker/compose.ray.yaml: the Ray head (learner) and two worker containers; once the run is
#      under way one worker container is killed (`docker kill`): the run must finish on the other
#      worker (its runner restarted there by Ray), say so in its log, and account for every episode;
#   5. removes what it created: containers, networks, volumes, the two images (KEEP_IMAGES=1 keeps
#      them) and the output folder; the base images stay.
# Each step ends with a line "== docker: STEP (N s)". Run from anywhere: scripts/test-docker.sh
# Environment: GRIDSIM_EPISODES (per compose trainer, default 6), GRIDSIM_RAY_EPISODES (default 100),
# KEEP_IMAGES=1, KEEP_RUNS=1 (keep and print the output folder).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$SECONDS
t_step=$SECONDS
step() { echo "== docker: $1 ($((SECONDS - t_step)) s)"; t_step=$SECONDS; }
fail() { echo "test-docker.sh: FAILED: $*" >&2; exit 1; }
# `has PATTERN CMD...`: CMD's output (stdout and stderr) contains PATTERN. Not `CMD | grep -q`:
# under pipefail that pipeline fails when grep -q stops reading at its first match and CMD, still
# writing, gets SIGPIPE (exit 141), which made a present line look absent.
has() { local out; out=$("${@:2}" 2>&1) || true; grep -q -- "$1" <<<"$out"; }

docker info >/dev/null 2>&1 || fail "no Docker engine answers (docker info)"
if docker compose version >/dev/null 2>&1; then compose=(docker compose); else compose=(docker-compose); fi
"${compose[@]}" version >/dev/null 2>&1 || fail "no Docker Compose (docker compose, docker-compose)"
export DOCKER_BUILDKIT=0 COMPOSE_DOCKER_CLI_BUILD=0

server_image=gridsim-server
trainer_image=gridsim-trainer
export GRIDSIM_SERVER_IMAGE=$server_image GRIDSIM_TRAINER_IMAGE=$trainer_image
py=python3
[ -x .venv/bin/python ] && py=.venv/bin/python
tag="gt$$"
work="$(mktemp -d /tmp/gridsim-docker-test.XXXXXX)"
chmod 755 "$work"
mkdir -p "$work/runs"
# The containers run as a non-root user (the invoking one; root's runs use 10001, the image's).
uid=$(id -u) gid=$(id -g)
if [ "$uid" = 0 ]; then uid=10001 gid=10001; chown "$uid:$gid" "$work/runs"; fi
export GRIDSIM_UID=$uid GRIDSIM_GID=$gid GRIDSIM_RUNS="$work/runs"
export GRIDSIM_EPISODES="${GRIDSIM_EPISODES:-6}" GRIDSIM_RAY_EPISODES="${GRIDSIM_RAY_EPISODES:-100}"
export GRIDSIM_RAY_TOKEN="$("$py" -c 'import secrets; print(secrets.token_hex(32))')"
export GRIDSIM_PORT="$("$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
c_train=("${compose[@]}" -p "${tag}train" -f docker/compose.yaml)
c_ray=("${compose[@]}" -p "${tag}ray" -f docker/compose.ray.yaml)
extra=()   # containers started with docker run

cleanup() {
  local rc=$?
  set +e
  if [ "$rc" != 0 ]; then
    echo "--- logs (the run failed)"
    "${c_train[@]}" logs --no-color --tail 40 2>&1 | tail -n 120
    "${c_ray[@]}" logs --no-color --tail 60 2>&1 | tail -n 160
  fi
  [ ${#extra[@]} -gt 0 ] && docker rm -f "${extra[@]}" >/dev/null 2>&1
  "${c_train[@]}" down -v --remove-orphans -t 5 >/dev/null 2>&1
  "${c_ray[@]}" down -v --remove-orphans -t 5 >/dev/null 2>&1
  if [ "${KEEP_IMAGES:-0}" != 1 ]; then
    docker rmi "$trainer_image" "$server_image" >/dev/null 2>&1
    docker image prune -f >/dev/null 2>&1   # the dangling layers of earlier builds of those tags
  fi
  if [ "${KEEP_RUNS:-0}" = 1 ]; then echo "test-docker.sh: outputs kept in $work/runs"; else rm -rf "$work"; fi
  [ "$rc" = 0 ] || echo "test-docker.sh: FAILED with exit code $rc after $((SECONDS - start)) s" >&2
}
trap cleanup EXIT

# -- 1. images ---------------------------------------------------------------------------------
docker/build.sh
step "build"

# -- 2. the server image -----------------------------------------------------------------------
[ "$(docker image inspect -f '{{.Config.User}}' "$server_image")" = "10001:10001" ] || fail "server image user: $(docker image inspect -f '{{.Config.User}}' "$server_image")"
has '"gridsim","health"' docker image inspect -f '{{json .Config.Healthcheck.Test}}' "$server_image" || fail "server image has no gridsim health HEALTHCHECK"
[ "$(docker run --rm --entrypoint id "$server_image" -u)" = 10001 ] || fail "the server does not run as uid 10001"
# A folder of case folders, mounted read-only: a copy of the 9-bus case under another name.
mkdir -p "$work/cases/mounted9"
cp cases/ieee9/ieee9.raw cases/ieee9/ieee9.dyr "$work/cases/mounted9/"
chmod -R a+rX "$work/cases"
cid=$(docker run -d -e RUST_LOG=info -v "$work/cases:/cases:ro" "$server_image" --case-dir /cases --shutdown-grace 5)
extra+=("$cid")
for _ in $(seq 60); do
  h=$(docker inspect -f '{{.State.Health.Status}}' "$cid")
  [ "$h" = healthy ] && break
  [ "$(docker inspect -f '{{.State.Running}}' "$cid")" = true ] || { docker logs "$cid"; fail "server with --case-dir exited"; }
  sleep 1
done
[ "$h" = healthy ] || { docker logs "$cid"; fail "server with --case-dir is $h after 60 s"; }
has 'cases=ieee9, mounted9' docker logs "$cid" || { docker logs "$cid"; fail "the mounted case is not served"; }
[ "$(docker exec "$cid" gridsim health)" = SERVING ] || fail "gridsim health in the container"
docker rm -f "$cid" >/dev/null
extra=()
step "server image: user 10001, HEALTHCHECK healthy, --case-dir on a mounted folder"

# -- 3. one server, two trainers ---------------------------------------------------------------
"${c_train[@]}" up -d --no-build
server_cid=$("${c_train[@]}" ps -q server)
trainers=($("${c_train[@]}" ps -q trainer-deviation trainer-history))
[ ${#trainers[@]} = 2 ] || fail "expected 2 trainer containers, got ${#trainers[@]}"
[ "$(docker inspect -f '{{.State.Health.Status}}' "$server_cid")" = healthy ] || fail "the trainers started before the server was healthy"
# From the host, through the published loopback port, with the host-built gridsim.
[ "$(docker/bin/gridsim health --target "127.0.0.1:$GRIDSIM_PORT")" = SERVING ] || fail "gridsim health from the host"
codes=$(timeout 900 docker wait "${trainers[@]}" | tr '\n' ' ') || fail "the trainers did not finish in 900 s"
[ "$codes" = "0 0 " ] || fail "trainer exit codes: $codes"
"$py" - "$work/runs" "$GRIDSIM_EPISODES" <<'PY'
import csv, json, sys
from pathlib import Path
runs, n = Path(sys.argv[1]), int(sys.argv[2])
seen = {}
# The rewards in force, as the server names them: deviation = eq. (9), history = eq. (12).
for name, kind in (("ddpg-ieee9-deviation-s1", "REWARD_KIND_EQ9"), ("ddpg-ieee9-history-s2", "REWARD_KIND_EQ12")):
    out = runs / name
    for f in ("actor.pt", "checkpoint.pt", "returns.csv", "reward.png", "train_summary.json"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, (out / f)
    rows = list(csv.DictReader(open(out / "returns.csv")))
    assert [int(r["episode"]) for r in rows] == list(range(1, n + 1)), rows
    s = json.loads((out / "train_summary.json").read_text())
    assert s["episodes"] == n and s["steps_this_run"] == sum(int(r["length"]) for r in rows) > 0, s
    assert s["reward"]["kind"] == kind, s["reward"]
    seen[name] = [r["server_seed"] for r in rows]
a, b = seen.values()
assert a != b, "both trainers played the same episodes: their seeds do not differ"
print(f"outputs: 2 runs x {n} episodes, rewards deviation/history, different episodes")
PY
"${c_train[@]}" run --rm --no-deps --entrypoint gridsim-eval trainer-deviation --target server:50051 \
  --checkpoint /runs/ddpg-ieee9-deviation-s1/actor.pt --out /runs/eval-deviation >/dev/null
for f in summary.json details.json eval.csv; do [ -s "$work/runs/eval-deviation/$f" ] || fail "gridsim-eval wrote no $f"; done
step "compose.yaml: 2 trainers x $GRIDSIM_EPISODES episodes, outputs, health, gridsim-eval"

# SIGTERM with a trainer connected and stepping: the server must exit 0 within 10 s (docker stop
# would SIGKILL it at 10 s: exit code 137).
"${c_train[@]}" run -d --no-deps --name "${tag}-long" trainer-deviation --target server:50051 --episodes 1000 \
  --out /runs/long --no-progress >/dev/null
extra+=("${tag}-long")
for _ in $(seq 120); do has "gridsim-train: case" docker logs "${tag}-long" && break; sleep 0.5; done
has "gridsim-train: case" docker logs "${tag}-long" || { docker logs "${tag}-long"; fail "the long trainer did not start"; }
sleep 2
t0=$("$py" -c 'import time; print(time.time())')
docker stop -t 10 "$server_cid" >/dev/null
stop_s=$("$py" -c "import time; print(f'{time.time() - $t0:.1f}')")
code=$(docker inspect -f '{{.State.ExitCode}}' "$server_cid")
[ "$code" = 0 ] || { docker logs "$server_cid" | tail; fail "the server exited with $code on SIGTERM (after $stop_s s)"; }
"$py" -c "import sys; sys.exit(0 if $stop_s < 10 else 1)" || fail "the SIGTERM stop took $stop_s s"
has "shutting down" docker logs "$server_cid" || fail "the server did not log its graceful stop"
"${c_train[@]}" down -v --remove-orphans -t 5 >/dev/null 2>&1
docker rm -f "${extra[@]}" >/dev/null 2>&1 || true
extra=()
step "SIGTERM stop with a trainer connected: exit 0 in $stop_s s"

# -- 4. the Ray cluster, one worker killed mid-run ---------------------------------------------
"${c_ray[@]}" up -d --no-build
head_cid=$("${c_ray[@]}" ps -q ray-head)
w1=$("${c_ray[@]}" ps -q ray-worker-1)
w2=$("${c_ray[@]}" ps -q ray-worker-2)
ip_of() { docker inspect -f '{{range .NetworkSettings.Networks}}{{.IPAddress}}{{end}}' "$1"; }
ip1=$(ip_of "$w1") ip2=$(ip_of "$w2")
# Under way: both runners report, and the first ten episodes have been learnt from.
for _ in $(seq 600); do
  has "^episode 10/" docker logs "$head_cid" && break
  [ "$(docker inspect -f '{{.State.Running}}' "$head_cid")" = true ] || break
  sleep 0.5
done
has "^episode 10/" docker logs "$head_cid" || fail "the Ray run did not reach episode 10 in 300 s"
has "on $ip2," docker logs "$head_cid" || fail "no runner on ray-worker-2 ($ip2)"
docker kill "$w2" >/dev/null
killed_at=$(docker logs "$head_cid" 2>&1 | grep -c '^episode ' || true)
code=$(timeout 600 docker wait "$head_cid") || fail "the Ray run did not finish in 600 s after the kill"
logs=$(docker logs "$head_cid" 2>&1)
[ "$code" = 0 ] || { echo "$logs" | tail -n 40; fail "the Ray head exited with $code"; }
echo "$logs" | grep -E "worker [0-9] died \(pid [0-9]+ on $ip2\) and was restarted by Ray \(pid [0-9]+ on $ip1\)" ||
  { echo "$logs" | tail -n 40; fail "the learner did not report the killed worker's runner restarted on ray-worker-1"; }
"$py" - "$work/runs/ddpg-ieee9-ray" "$GRIDSIM_RAY_EPISODES" "$ip1" "$ip2" <<'PY'
import csv, json, sys
from pathlib import Path
out, n, ip1, ip2 = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
for f in ("actor.pt", "checkpoint.pt", "returns.csv", "reward.png", "train_summary.json"):
    assert (out / f).is_file(), f
rows = list(csv.DictReader(open(out / "returns.csv")))
assert len(rows) == n and len({r["server_seed"] for r in rows}) == n, "an episode lost or played twice"
s = json.loads((out / "train_summary.json").read_text())
assert s["episodes"] == n and s["ray"]["nodes"] == 3 and s["ray"]["workers"] == 2, s["ray"]
start = {w["worker"]: w["node"] for w in s["ray"]["workers_at_start"]}
assert sorted(start.values()) == sorted([ip1, ip2]), start  # one runner per worker container
[r] = s["worker_restarts"]
assert start[r["worker"]] == ip2 and r["node"] == ip1 and r["new_pid"] != r["old_pid"], r
assert s["workers_lost"] == [], s["workers_lost"]
print(f"Ray: {n} episodes, worker {r['worker']} moved from {ip2} to {ip1} after {r['after_episodes']} episodes")
PY
"${c_ray[@]}" down -v --remove-orphans -t 5 >/dev/null 2>&1
step "compose.ray.yaml: $GRIDSIM_RAY_EPISODES episodes on 2 Ray workers, ray-worker-2 killed after ~$((killed_at * 10)) episodes, finished on ray-worker-1"

echo "== docker: all passed ($((SECONDS - start)) s; cleaning up)"
