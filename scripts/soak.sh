#!/usr/bin/env bash
# A soak: EPISODES back-to-back training episodes of a small BDQ network on
# the office (two January days each, varied weather), printing every 50
# episodes (EVERY=n: every n) the trainer's resident memory, open file
# descriptors, child processes (zombies counted apart) and seconds per
# episode. The replay buffer holds 4096 transitions (CAPACITY=n: n), full
# after 22 episodes, so that from then on flat figures mean nothing leaks;
# a larger CAPACITY shows what each stored transition costs.
#   scripts/soak.sh [EPISODES]      (default 300)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
episodes="${1:-300}"
every="${EVERY:-50}"   # report every this many episodes
capacity="${CAPACITY:-4096}"
scripts/setup.sh > /dev/null
cargo build --release --quiet -p octopus -p octopus-agents -p octopus-cosim
scratch="$(mktemp -d)"
cat > "$scratch/soak.toml" <<TOML
model = "$root/energyplus_models/octopus_office/octopus_office.toml"
[agent]
trunk = [64, 32]
branch_hidden = 32
batch_size = 32
learning_starts = 64
buffer_capacity = $capacity
[training]
periods = ["1/9-1/10"]
checkpoint_every = 25
TOML
target/release/octopus train --agent bdq --config "$scratch/soak.toml" --episodes "$episodes" \
  --out "$scratch/run" --quiet > "$scratch/train.log" 2>&1 &
pid=$!
trap 'kill $pid 2> /dev/null || true; rm -rf "$scratch"' EXIT
csv="$scratch/run/episodes.csv"
printf '%8s %10s %6s %9s %8s %12s\n' episodes rss_mib fds children zombies s_per_episode
reported=0
while kill -0 "$pid" 2> /dev/null; do
  done_episodes=$(( $( (wc -l < "$csv") 2> /dev/null || echo 1) - 1 ))
  if (( done_episodes >= reported + every || (done_episodes == 1 && reported == 0) )); then
    rss=$(awk '/^VmRSS/ {printf "%.1f", $2 / 1024}' "/proc/$pid/status")
    fds=$(ls "/proc/$pid/fd" | wc -l)
    # (ps exits 1 when the trainer has no child at that moment.)
    children=$( (ps --ppid "$pid" -o pid= || true) | wc -l)
    zombies=$( (ps --ppid "$pid" -o stat= || true) | grep -c '^Z' || true)
    # The mean wall time of the episodes since the last report (column 13, wall_s).
    per=$(tail -n +2 "$csv" | awk -F, -v from="$reported" 'NR > from {s += $(NF-3); n++} END {if (n) printf "%.2f", s / n; else printf "-"}')
    printf '%8d %10s %6d %9d %8d %12s\n' "$done_episodes" "$rss" "$fds" "$children" "$zombies" "$per"
    reported=$done_episodes
  fi
  sleep 0.2
done
wait "$pid" || { echo "soak: training failed:"; tail -20 "$scratch/train.log"; exit 1; }
echo "soak: $episodes episodes done; EnergyPlus processes left: $(pgrep -c -f "$scratch" || true)"
