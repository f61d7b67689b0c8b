#!/usr/bin/env bash
# Training throughput: EPISODES (default 4) January episodes of one agent
# with one configuration, nothing else running. Prints seconds per episode,
# environment steps and learner updates per second, and how busy each core
# was (from /proc/stat) while it ran.
#
#   scripts/bench-training.sh [CONFIG] [EPISODES]      AGENT=bdq|ddqn-hvac
#
# CONFIG defaults to the office's own settings (ours-chicago.toml); give
# energyplus_models/octopus_office/experiments/sweeps/paper-chicago.toml for the
# paper's. OMP_NUM_THREADS is passed through (libtorch's thread count).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
cargo build --release --quiet -p octopus -p octopus-agents -p octopus-cosim
config="${1:-energyplus_models/octopus_office/experiments/main/ours-chicago.toml}"
episodes="${2:-4}"
agent="${AGENT:-bdq}"
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
# Every episode January: the throughput of the issue's 1000 January episodes.
sed -e 's/^periods = .*/periods = ["january"]/' "$config" > "$scratch/config.toml"
config_dir="$(cd "$(dirname "$config")" && pwd)"
sed -i -e "s|^model = \"\\(.*\\)\"|model = \"$config_dir/\\1\"|" "$scratch/config.toml"

cpu_times() { awk '/^cpu[0-9]/ { print $1, $2 + $3 + $4 + $7 + $8, $2 + $3 + $4 + $5 + $6 + $7 + $8 }' /proc/stat; }
cpu_times > "$scratch/before"
started=$(date +%s.%N)
target/release/octopus train --agent "$agent" --config "$scratch/config.toml" --episodes "$episodes" \
  --out "$scratch/run" --quiet > "$scratch/train.log"
ended=$(date +%s.%N)
cpu_times > "$scratch/after"

python3 - "$scratch/run/episodes.csv" "$scratch/before" "$scratch/after" "$started" "$ended" "$config" "$agent" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
started, ended = float(sys.argv[4]), float(sys.argv[5])
wall = ended - started
steps = sum(int(r["steps"]) for r in rows)
learner = sum(float(r["learner_s"]) for r in rows)
session = sum(float(r["wall_s"]) for r in rows)
state = __import__("json").load(open(sys.argv[1].replace("episodes.csv", "checkpoint/state.json")))
updates = state["learn_steps"]
print(f"{sys.argv[7]} with {sys.argv[6]}: {len(rows)} January episodes, {steps} steps, {updates} updates")
print(f"  wall {wall:.1f} s: {wall / len(rows):.2f} s per episode (sessions {session / len(rows):.2f} s, "
      f"learner {learner / len(rows):.2f} s)")
print(f"  {steps / wall:.0f} environment steps/s, {updates / wall:.0f} updates/s, "
      f"{1e3 * learner / max(updates, 1):.2f} ms per update (with action selection)")
print(f"  1000 January episodes: {1000 * wall / len(rows) / 60:.0f} min")
# The first episode learns only from the step that fills the buffer to
# learning_starts on; every later one owes a full episode's updates.
if len(rows) > 1:
    setup = (wall - session) / len(rows)
    later = [float(r["wall_s"]) + setup for r in rows[1:]]
    steady = sum(later) / len(later)
    print(f"  episodes after the first: {steady:.2f} s each (learner "
          f"{sum(float(r['learner_s']) for r in rows[1:]) / len(later):.2f} s, EnergyPlus and the rest "
          f"{sum(float(r['energyplus_s']) for r in rows[1:]) / len(later):.2f} s); at that pace 1000 January "
          f"episodes take {1000 * steady / 60:.0f} min")
if len(rows) >= 8:
    # The buffer grows over a run and sampling from it costs a little more.
    last = rows[-(len(rows) // 4):]
    pace = sum(float(r["wall_s"]) + setup for r in last) / len(last)
    print(f"  the last {len(last)} episodes: {pace:.2f} s each (learner "
          f"{sum(float(r['learner_s']) for r in last) / len(last):.2f} s); at that pace 1000 take {1000 * pace / 60:.0f} min")
before = {l.split()[0]: l.split()[1:] for l in open(sys.argv[2])}
for line in open(sys.argv[3]):
    cpu, busy, total = line.split()
    b0, t0 = map(float, before[cpu])
    print(f"  {cpu}: {100 * (float(busy) - b0) / max(float(total) - t0, 1):.0f} % busy")
PY
