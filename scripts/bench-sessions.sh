#!/usr/bin/env bash
# Environment throughput without the learner: N greedy January sessions of
# the shipped Chicago BDQ agent at once (each its own EnergyPlus and its own
# octopus process, as N training workers would run them), for each N given.
# Prints environment steps per second and each core's load, so that what a
# second worker could add is measured rather than assumed. The first round
# pays for cold caches: give `1 2 1 2` and read the later rounds.
#
#   scripts/bench-sessions.sh [N ...]        default: 1 2
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
cargo build --release --quiet -p octopus -p octopus-agents -p octopus-cosim
agent=energyplus_models/octopus_office/agents/chicago/bdq
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
cpu_times() { awk '/^cpu[0-9]/ { print $1, $2 + $3 + $4 + $7 + $8, $2 + $3 + $4 + $5 + $6 + $7 + $8 }' /proc/stat; }
for n in "${@:-1 2}"; do
  for sessions in $n; do
    rm -rf "$scratch"/"$sessions"-*
    cpu_times > "$scratch/before"
    started=$(date +%s.%N)
    for k in $(seq "$sessions"); do
      # A different weather seed per session, as workers on different seeds.
      OMP_NUM_THREADS=1 target/release/octopus eval --checkpoint "$agent" --weather chicago --period january \
        --weather-seed $((1000000 + k)) --out "$scratch/$sessions-$k" --json > "$scratch/$sessions-$k.json" &
    done
    wait
    ended=$(date +%s.%N)
    cpu_times > "$scratch/after"
    python3 - "$sessions" "$started" "$ended" "$scratch" <<'PY'
import json, sys
sessions, started, ended, scratch = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
steps = sum(json.loads(open(f"{scratch}/{sessions}-{k}.json").read().splitlines()[-1])["steps"]
            for k in range(1, sessions + 1))
wall = ended - started
before = {l.split()[0]: l.split()[1:] for l in open(f"{scratch}/before")}
load = []
for line in open(f"{scratch}/after"):
    cpu, busy, total = line.split()
    b0, t0 = map(float, before[cpu])
    load.append(f"{cpu} {100 * (float(busy) - b0) / max(float(total) - t0, 1):.0f} %")
print(f"{sessions} session(s) at once: {steps} steps in {wall:.2f} s, {steps / wall:.0f} environment steps/s "
      f"(process start-up and EnergyPlus's warm-up included); {', '.join(load)} busy")
PY
  done
done
