#!/usr/bin/env bash
# The budget curve of the January question (experiments/budget/README.md,
# where the rule that reads it was committed before the runs finished):
#
#   scripts/budget.sh train   BDQ and DDQN-HVAC, Chicago and Merced, seeds 0-3 (SEEDS), at
#                             the main settings, to 240 episodes (all at once; a run cut
#                             short resumes from its last checkpoint, replay buffer included)
#   scripts/budget.sh eval    every run's snapshot at each 20 episodes, greedy on the TMY3
#                             January and July, appended to results/data/budget.csv (rows
#                             there already are not measured again)
#   scripts/budget.sh check   each run's first 80 episodes against the committed main run's
#                             (results/data/training), and budget.csv's 80-episode rows
#                             against seeds.csv's
#
#   scripts/budget.sh bin     the training build (below) into BUDGET_RUNS/bin, made anew
#
# BUDGET_RUNS (default /work/budget-runs, outside the work tree, which a new
# session lays anew) holds the runs; OCTOPUS the binaries that train and
# evaluate (default BUDGET_RUNS/bin: commit 133961c with the patch beside
# the rule, built the first time), apart from the checkout so that it can
# be rebuilt while they train; BUDGET_EPISODES (240) and BUDGET_EVERY (20)
# the budget and the snapshots measured.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
runs="${BUDGET_RUNS:-/work/budget-runs}"
episodes="${BUDGET_EPISODES:-240}"
every="${BUDGET_EVERY:-20}"
data=energyplus_models/octopus_office/results/data
table="$data/budget.csv"
mkdir -p "$runs"

# The build the runs train with (experiments/budget/README.md, "The
# build"): 133961c's, which the committed main runs trained with, and its
# checkpoints made to keep the replay buffer's sampling state.
build=133961c
patch=energyplus_models/octopus_office/experiments/budget/$build-sampling-state.patch
make_bin() {
  scripts/setup.sh
  rm -rf "$runs/src"
  git worktree prune
  git worktree add --force --detach "$runs/src" "$build" > /dev/null
  git -C "$runs/src" apply "$root/$patch"
  ln -sfn "$root/.venv" "$runs/src/.venv"
  (cd "$runs/src" && CARGO_TARGET_DIR="$runs/target" cargo build --release --locked --quiet -p octopus -p octopus-agents)
  mkdir -p "$runs/bin"
  cp "$runs/target/release/octopus" "$runs/target/release/octopus-agents" "$runs/bin/"
  echo "$build + $(basename "$patch")" > "$runs/bin/BUILD"
}
if [ "${1:-}" = bin ] || { [ -z "${OCTOPUS:-}" ] && [ ! -x "$runs/bin/octopus" ]; }; then
  make_bin
fi
export OCTOPUS="${OCTOPUS:-$runs/bin/octopus}"
[ "${1:-}" != bin ] || exit 0
# Snapshots are measured with today's `octopus eval` (EVALUATOR), which
# breaks the energy down and hands branches to the rule book.
evaluator="${EVALUATOR:-$root/target/release/octopus}"

config_of() {
  if [ "$2" = ddqn-hvac ]; then echo "energyplus_models/octopus_office/experiments/main/ddqn-$1.toml"
  else echo "energyplus_models/octopus_office/experiments/main/ours-$1.toml"; fi
}

case "${1:-}" in
  train)
    # The main settings as the committed runs had them, seeds made as
    # experiments.sh's `seeded` makes them, plus `save_replay = true`, so
    # that a run cut short (a session ends, a machine goes) resumes with
    # its replay buffer; saving it changes nothing of the training.
    mkdir -p "$runs/configs"
    queue=()
    for seed in ${SEEDS:-0 1 2 3}; do
      for city in chicago merced; do
        for agent in ${AGENTS:-bdq ddqn-hvac}; do
          name=$city-$agent; [ "$seed" = 0 ] || name=$name-seed$seed
          config="$runs/configs/$name.toml"
          sed -e "s#^model = \"\.\./\.\./#model = \"$root/energyplus_models/octopus_office/#" \
            -e "s#^\[training\]\$#[training]\nsave_replay = true#" "$(config_of "$city" "$agent")" > "$config"
          [ "$seed" = 0 ] || sed -i "s#^\[agent\]\$#[agent]\nseed = $seed#" "$config"
          queue+=("$agent $config $name")
        done
      done
    done
    export OMP_NUM_THREADS=1
    for entry in "${queue[@]}"; do
      read -r agent config name <<< "$entry"
      if [ -f "$runs/$name/checkpoint/state.json" ]; then where=(--resume "$runs/$name"); else where=(--out "$runs/$name"); fi
      # The committed runs trained over BCVTB, unpinned: today's build needs
      # the flags to say so, 133961c's knows none (TRAIN_FLAGS=).
      # shellcheck disable=SC2086 # TRAIN_FLAGS is a list of flags
      "$OCTOPUS" train --agent "$agent" --config "$config" --episodes "$episodes" "${where[@]}" --quiet \
        ${TRAIN_FLAGS---transport bcvtb --pin off} > "$runs/$name.log" 2>&1 &
    done
    wait
    ;;
  eval)
    # seeds.csv's columns, then where the HVAC's energy went.
    header="city,agent,run,seed,episodes,period,energy_kwh,hvac_kwh,lights_kwh,pmv_violation,illuminance_violation,co2_violation,heating_kwh,cooling_kwh,fans_kwh"
    [ -f "$table" ] || echo "$header" > "$table"
    for city in chicago merced; do
      for agent in bdq ddqn-hvac; do
        config=$(config_of "$city" "$agent")
        for run in "$runs/$city-$agent" "$runs/$city-$agent"-seed{1,2,3}; do
          name=$(basename "$run")
          for snapshot in "$run"/snapshots/episode-*; do
            [ -f "$snapshot/state.json" ] || continue
            at=$((10#${snapshot##*episode-}))
            [ $((at % every)) = 0 ] || continue
            for period in january july; do
              if grep -q "^\"$city\",\"$agent\",\"$name\",[0-9]*,$at,\"$period\"," "$table"; then continue; fi
              out=$(mktemp -d)
              "$evaluator" eval --transport bcvtb --checkpoint "$snapshot" --config "$config" --weather "$city" \
                --period "$period" --json --out "$out/eval" < /dev/null | tail -1 |
                jq -r --arg city "$city" --arg agent "$agent" --arg run "$name" --arg period "$period" \
                  --argjson state "$(cat "$snapshot/state.json")" \
                  '[$city, $agent, $run, $state.hyperparameters.seed, $state.episodes, $period, .energy_kwh,
                    .hvac_kwh, .lights_kwh, .pmv.violation_rate, .illuminance.violation_rate,
                    .co2.violation_rate, .heating_kwh, .cooling_kwh, .fans_kwh] | @csv' >> "$table"
              rm -rf "$out"
            done
          done
        done
      done
    done
    # One order whatever order the snapshots were measured in.
    { head -1 "$table"; tail -n +2 "$table" | sort -t, -k1,3 -k5,5n -k6,6; } > "$table.sorted"
    mv "$table.sorted" "$table"
    echo "budget.csv: $(($(wc -l < "$table") - 1)) rows"
    ;;
  branches)
    # Where BDQ's energy goes, branch by branch: the shipped agent and the
    # last agents (80 episodes) of seeds 0-3 (these runs' snapshots) and
    # 4-7 (SEED_RUNS, the main runs trained again), greedy on the TMY3,
    # first as they are, then with each non-HVAC branch handed to the rule
    # book (DDQN-HVAC's lights, blind and window), then all three at once.
    seed_runs="${SEED_RUNS:-/work/seed-runs}"
    branches="$data/branches.csv"
    echo "city,source,run,seed,episodes,period,ruled,energy_kwh,hvac_kwh,lights_kwh,heating_kwh,cooling_kwh,fans_kwh,pmv_violation,illuminance_violation,co2_violation" > "$branches.new"
    for city in chicago merced; do
      agents=("shipped:energyplus_models/octopus_office/agents/$city/bdq")
      for run in "$runs/$city-bdq" "$runs/$city-bdq"-seed{1,2,3}; do agents+=("last:$run/snapshots/episode-0080"); done
      for run in "$seed_runs/$city-bdq"-seed{4,5,6,7}; do agents+=("last:$run/checkpoint"); done
      for entry in "${agents[@]}"; do
        source=${entry%%:*} checkpoint=${entry#*:}
        # A seed not trained that far yet is measured by a later call.
        [ -f "$checkpoint/state.json" ] || { echo "branches: no agent in $checkpoint yet" >&2; continue; }
        case "$checkpoint" in
          */snapshots/*) name=$(basename "$(dirname "$(dirname "$checkpoint")")") ;;
          */checkpoint) name=$(basename "$(dirname "$checkpoint")") ;;
          *) name=shipped ;;
        esac
        if [ "$source" = last ] && [ "$(jq .episodes "$checkpoint/state.json")" != 80 ]; then
          echo "branches: $checkpoint is not a last agent of 80 episodes" >&2; exit 1
        fi
        for period in january july; do
          for ruled in none lighting blind window lighting,blind,window; do
            flags=()
            [ "$ruled" = none ] || for branch in ${ruled//,/ }; do flags+=(--rule-branch "$branch"); done
            out=$(mktemp -d)
            "$evaluator" eval --transport bcvtb --checkpoint "$checkpoint" "${flags[@]}" \
              --config "$(config_of "$city" bdq)" --weather "$city" --period "$period" --json --out "$out/eval" \
              < /dev/null | tail -1 |
              jq -r --arg city "$city" --arg source "$source" --arg run "$name" --arg period "$period" \
                --arg ruled "$ruled" --argjson state "$(cat "$checkpoint/state.json")" \
                '[$city, $source, $run, $state.hyperparameters.seed, $state.episodes, $period, $ruled, .energy_kwh,
                  .hvac_kwh, .lights_kwh, .heating_kwh, .cooling_kwh, .fans_kwh, .pmv.violation_rate,
                  .illuminance.violation_rate, .co2.violation_rate] | @csv' >> "$branches.new"
            rm -rf "$out"
          done
        done
      done
    done
    mv "$branches.new" "$branches"
    echo "branches.csv: $(($(wc -l < "$branches") - 1)) rows"
    ;;
  check)
    status=0
    for city in chicago merced; do
      for agent in bdq ddqn-hvac; do
        for name in "$city-$agent" "$city-$agent"-seed{1,2,3}; do
          new="$runs/$name/episodes.csv"
          [ -f "$new" ] || { echo "check: $name has not started"; continue; }
          # Every column but the three wall-clock ones, over the episodes both have.
          verdict=$(python3 - "$data/training/$name.csv" "$new" <<'PY'
import csv, sys
clocks = {"wall_s", "learner_s", "energyplus_s"}
def rows(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in clocks} for row in csv.DictReader(f)][:80]
committed, new = rows(sys.argv[1]), rows(sys.argv[2])
same = committed[: len(new)] == new
print(("equal" if same else "differ") + f" {len(new)}")
PY
)
          if [ "${verdict% *}" = equal ]; then
            echo "check: $name's first ${verdict#* } episodes equal the committed run's"
          else
            echo "check: $name differs from the committed run within its first ${verdict#* } episodes"
            status=1
          fi
        done
      done
    done
    if [ -f "$table" ]; then
      while IFS= read -r row; do
        if grep -qxF "$row" "$data/seeds.csv"; then :; else echo "check: not in seeds.csv: $row"; status=1; fi
      done < <(awk -F, '$5 == 80' "$table" | cut -d, -f1-12)
      echo "check: $(awk -F, '$5 == 80' "$table" | wc -l) rows at 80 episodes compared with seeds.csv"
    fi
    exit $status
    ;;
  *)
    sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//' >&2
    exit 2
    ;;
esac
