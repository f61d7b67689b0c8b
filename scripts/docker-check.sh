#!/usr/bin/env bash
# Builds the image and runs it every way this project's users do, printing
# one verdict line per step:
#
#   engine   Docker installed (Debian's docker.io and docker-compose) and
#            dockerd started, if absent
#   bases    the public bases if the registry answers, else local stand-ins
#            (scripts/docker-base.sh)
#   build    the image, and again from the warm cache; its size
#   run      `run --period 1/9-1/10 --json` in the container beside the
#            checkout's `octopus run`: the same summary
#   agents   train (one episode), eval and compare with a mounted run folder
#   compose  a one-episode compose training, then the service stopped
#            mid-run and started again: every episode once in episodes.csv
#   swarm    two services deployed as a stack on a one-node swarm, one task
#            killed mid-run (docker kill), restarted by Swarm and resumed
#
# It cleans up what it made (containers, the stack, the swarm, volumes, its
# scratch folder), not the image. Not part of scripts/test.sh: it needs root
# and several GB. COLD=1 builds the first time without the cache.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
service="${SERVICE:-ours-chicago-ddqn-hvac}"
second="${SECOND_SERVICE:-ours-merced-ddqn-hvac}"
scratch="$(mktemp -d /tmp/octopus-docker-check.XXXXXX)"
failed=0
verdict() { printf 'docker-check: %-8s %s\n' "$1" "$2"; }
fail() { verdict "$1" "FAILED: $2"; failed=1; }
cleanup() {
  docker stack rm octopus-check > /dev/null 2>&1 && sleep 5
  docker swarm leave --force > /dev/null 2>&1
  docker-compose --project-directory "$scratch/compose" -f "$root/docker-compose.yml" down -v > /dev/null 2>&1
  docker volume rm octopus-check_runs > /dev/null 2>&1
  rm -rf "$scratch"
}
trap cleanup EXIT

# episodes FILE: the episode numbers in a training run's episodes.csv (from 0).
episodes() { [ -f "$1" ] && tail -n +2 "$1" | cut -d, -f1 | tr '\n' ' ' | sed 's/ $//'; }

# --- engine -------------------------------------------------------------
if ! docker info > /dev/null 2>&1; then
  if [ "$(id -u)" != 0 ]; then
    fail engine "no Docker engine answers, and installing or starting one needs root: run this with sudo"
    exit 1
  fi
  if ! command -v dockerd > /dev/null || ! command -v docker-compose > /dev/null || ! command -v debootstrap > /dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq docker.io docker-compose debootstrap > /dev/null
  fi
  (dockerd > /var/log/octopus-dockerd.log 2>&1 &)
  for _ in $(seq 60); do docker info > /dev/null 2>&1 && break; sleep 1; done
  docker info > /dev/null 2>&1 || { fail engine "dockerd did not start (see /var/log/octopus-dockerd.log)"; exit 1; }
  verdict engine "started dockerd $(docker info -f '{{.ServerVersion}}') ($(docker info -f '{{.Driver}}'), cgroup v$(docker info -f '{{.CgroupVersion}}'))"
else
  verdict engine "Docker $(docker info -f '{{.ServerVersion}}') answers"
fi
command -v docker-compose > /dev/null || { fail engine "docker-compose is missing (apt-get install docker-compose)"; exit 1; }

# --- bases --------------------------------------------------------------
if timeout 60 docker pull -q debian:bookworm-slim > /dev/null 2>&1 && timeout 300 docker pull -q rust:1-bookworm > /dev/null 2>&1; then
  builder=rust:1-bookworm runtime=debian:bookworm-slim
  verdict bases "the public images (rust:1-bookworm, debian:bookworm-slim)"
else
  if [ "$(id -u)" != 0 ]; then fail bases "the registry is out of reach and debootstrap needs root"; exit 1; fi
  scripts/docker-base.sh | sed 's/^/  /' || { fail bases "scripts/docker-base.sh failed"; exit 1; }
  builder=octopus-base/builder:bookworm runtime=octopus-base/runtime:bookworm
  verdict bases "the registry is out of reach: local stand-ins $builder and $runtime"
fi
export OCTOPUS_BUILDER=$builder OCTOPUS_RUNTIME=$runtime

# --- build --------------------------------------------------------------
build() {
  docker build --network host --build-arg BUILDER="$builder" --build-arg RUNTIME="$runtime" -t octopus "$@" . \
    > "$scratch/build.log" 2>&1
}
started=$(date +%s)
if build ${COLD:+--no-cache}; then
  first=$(( $(date +%s) - started ))
  started=$(date +%s)
  build
  warm=$(( $(date +%s) - started ))
  size=$(docker image inspect -f '{{.Size}}' octopus | awk '{ printf "%.0f MB", $1 / 1e6 }')
  verdict build "octopus: $size; built in $first s${COLD:+ (cold cache)}, again in $warm s (warm cache)"
else
  tail -30 "$scratch/build.log" >&2
  fail build "docker build failed (log above)"
  exit 1
fi

# --- run ----------------------------------------------------------------
summary='{energy_kwh, hvac_kwh, lights_kwh, steps, occupied_steps, pmv: .pmv.violation_rate,
  illuminance: .illuminance.violation_rate, co2: .co2.violation_rate}'
inside=$(docker run --rm octopus run --period 1/9-1/10 --json 2> "$scratch/run.err" | tail -1)
[ -x target/release/octopus ] || cargo build --release --locked --quiet -p octopus -p octopus-agents -p octopus-cosim
here=$(target/release/octopus run --period 1/9-1/10 --json --out "$scratch/run-here" | tail -1)
if [ -n "$inside" ] && [ "$(jq -c "$summary" <<< "$inside")" = "$(jq -c "$summary" <<< "$here")" ]; then
  verdict run "the container's summary equals the checkout's: $(jq -c "$summary" <<< "$inside")"
else
  fail run "container: ${inside:-$(tail -3 "$scratch/run.err")}; checkout: $here"
fi

# --- agents -------------------------------------------------------------
mkdir -p "$scratch/runs" && chown 1000:1000 "$scratch/runs"
in_runs() { docker run --rm -v "$scratch/runs:/octopus/runs" octopus "$@"; }
if in_runs train --agent ddqn-hvac --episodes 1 --out runs/train --quiet > "$scratch/agents.log" 2>&1 \
  && eval_json=$(in_runs eval --checkpoint runs/train/checkpoint --period 1/9-1/10 --json 2>> "$scratch/agents.log" | tail -1) \
  && compare_json=$(in_runs compare --ddqn runs/train/checkpoint --period 1/9-1/10 --json --out runs/compare 2>> "$scratch/agents.log" | tail -1); then
  kwh() { jq -r "$1 | . * 10 | round / 10"; }
  verdict agents "train: episodes [$(episodes "$scratch/runs/train/episodes.csv")]; eval: $(kwh .energy_kwh <<< "$eval_json") kWh; compare: DDQN-HVAC $(kwh '.["ddqn-hvac"].energy_kwh' <<< "$compare_json") kWh, rule-based $(kwh '.["rule-based"].energy_kwh' <<< "$compare_json") kWh"
else
  tail -5 "$scratch/agents.log" >&2
  fail agents "train, eval or compare failed in the container"
fi

# --- compose ------------------------------------------------------------
project="$scratch/compose"
mkdir -p "$project/runs/sweep" && chown 1000:1000 "$project/runs/sweep"
compose() { docker-compose --project-directory "$project" -f "$root/docker-compose.yml" "$@"; }
run_csv="$project/runs/sweep/chicago-ddqn-hvac/episodes.csv"
[ "$service" = ours-chicago-ddqn-hvac ] || run_csv="$project/runs/sweep/${service#ours-}/episodes.csv"
EPISODES=1 compose up --no-build --no-color "$service" > "$scratch/compose.log" 2>&1
one=$(episodes "$run_csv")
EPISODES=3 compose up --no-build --no-color -d "$service" >> "$scratch/compose.log" 2>&1
# Stopped while its third episode runs: the checkpoint is the first
# episode's (checkpoint_every = 4), so the second is dropped and run again.
for _ in $(seq 1200); do [ "$(episodes "$run_csv")" = "0 1" ] && break; sleep 0.25; done
compose stop "$service" >> "$scratch/compose.log" 2>&1
stopped=$(episodes "$run_csv")
EPISODES=3 compose up --no-build --no-color "$service" >> "$scratch/compose.log" 2>&1
final=$(episodes "$run_csv")
if [ "$one" = 0 ] && [ "$stopped" = "0 1" ] && [ "$final" = "0 1 2" ] && grep -q "resuming" "$scratch/compose.log"; then
  verdict compose "EPISODES=1: episodes [$one]; EPISODES=3 stopped in the third: [$stopped]; started again, resumed: [$final]"
else
  tail -10 "$scratch/compose.log" >&2
  fail compose "episodes after one: [$one], when stopped: [$stopped], at the end: [$final]"
fi

# --- swarm --------------------------------------------------------------
docker swarm init --advertise-addr 127.0.0.1 > /dev/null 2>&1 || docker info -f '{{.Swarm.LocalNodeState}}' | grep -q active
EPISODES=6 docker-compose -f docker-compose.yml -f docker-stack.yml config 2> /dev/null | /usr/bin/python3 -c '
import sys, yaml
stack = yaml.safe_load(sys.stdin)
keep = set(sys.argv[1:])
stack["services"] = {name: s for name, s in stack["services"].items() if name in keep}
for s in stack["services"].values():
    s.pop("build", None)
print(yaml.safe_dump(stack))' "$service" "$second" > "$scratch/stack.yml"
docker stack deploy -c "$scratch/stack.yml" octopus-check > "$scratch/swarm.log" 2>&1
# The stack's volume appears with its first task.
volume_dir=""
for _ in $(seq 60); do
  volume_dir=$(docker volume inspect -f '{{.Mountpoint}}' octopus-check_runs 2> /dev/null) && break
  sleep 1
done
swarm_csv="$volume_dir/sweep/${service#ours-}/episodes.csv"
[ "$service" = ours-chicago-ddqn-hvac ] && swarm_csv="$volume_dir/sweep/chicago-ddqn-hvac/episodes.csv"
# Killed in its fifth episode, after the checkpoint of its fourth
# (checkpoint_every = 4): Swarm restarts it, and it resumes there.
for _ in $(seq 2400); do [ "$(episodes "$swarm_csv")" = "0 1 2 3" ] && break; sleep 0.25; done
victim=$(docker ps -q --filter "label=com.docker.swarm.service.name=octopus-check_$service" | head -1)
before=$(episodes "$swarm_csv")
[ -n "$victim" ] && docker kill "$victim" > /dev/null
done_tasks() { docker service ps --filter desired-state=shutdown --format '{{.CurrentState}}' "octopus-check_$1" 2> /dev/null | grep -c Complete; }
for _ in $(seq 1200); do
  [ "$(done_tasks "$service")" -ge 1 ] && [ "$(done_tasks "$second")" -ge 1 ] && break
  sleep 0.5
done
states=$(docker service ps --format '{{.Name}} {{.CurrentState}} {{.Error}}' "octopus-check_$service" | sed 's/  */ /g' | tr '\n' ';')
after=$(episodes "$swarm_csv")
other=$(episodes "$volume_dir/sweep/${second#ours-}/episodes.csv")
[ "$second" = ours-merced-ddqn-hvac ] && other=$(episodes "$volume_dir/sweep/merced-ddqn-hvac/episodes.csv")
resumed=$(docker service logs "octopus-check_$service" 2>&1 | grep -c resuming)
if [ -n "$victim" ] && [ "$before" = "0 1 2 3" ] && [ "$after" = "0 1 2 3 4 5" ] && [ "$other" = "0 1 2 3 4 5" ] \
  && [ "$resumed" -ge 1 ]; then
  verdict swarm "two services to completion ($second: [$other]); $service killed after episodes [$before], restarted by Swarm and resumed: [$after] (tasks: $states)"
else
  fail swarm "killed: ${victim:-none}; $service: [$before] then [$after], resumed $resumed times; $second: [$other]; tasks: $states"
fi

exit $failed
