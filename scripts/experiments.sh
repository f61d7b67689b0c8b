#!/usr/bin/env bash
# The experiments of the office's results README, as they were run:
#
#   scripts/experiments.sh train-main   one BDQ and one DDQN-HVAC per city (ours-CITY.toml, ddqn-CITY.toml)
#   scripts/experiments.sh train-sweep  the subsystem ablation, the reward rows and the paper's settings
#   scripts/experiments.sh train-settings  the steps between the paper's settings and ours, and the
#                                      warm start after ours (run it after ship: it starts from the
#                                      shipped DDQN-HVAC agent)
#   scripts/experiments.sh select       each main agent chosen among its runs' snapshots (every
#                                      seed's, from SELECT_FROM episodes on) on two validation weathers
#   scripts/experiments.sh seeds        every seed's last agent, greedy on the TMY3 (runs/seeds.csv)
#   scripts/experiments.sh ensembles    the seeds' ensembles, last and chosen (after ENSEMBLES=1 select),
#                                      greedy on the TMY3 and held-out weather (runs/ensembles.csv)
#   scripts/experiments.sh compare      greedy runs of every trained agent beside the baselines
#   scripts/experiments.sh report       all of the above exported to results/data, then results/README.md
#                                      and its figures from that data and results/README.template.md
#   scripts/experiments.sh ship         the main agents, without replay or Adam, under agents/CITY/
#   scripts/experiments.sh restore      what report reads, rebuilt in RUNS from the committed results/data
#                                      where RUNS lacks it (a fresh machine): then compare and report
#   scripts/experiments.sh ceiling      what rules for the lights, blind and window add to the shipped
#                                      DDQN-HVAC's setpoints and to the setback's (RUNS/ceiling.csv)
#
# RUNS (default runs/experiments) holds the training runs and comparisons;
# MAIN_EPISODES (80, for BDQ and DDQN-HVAC alike) and SWEEP_EPISODES (24) set
# the budgets; SEEDS (default "0") the main agents' seeds, seed 0's run
# named CITY-AGENT and the others' CITY-AGENT-seedN; SELECT_FROM (40) the
# fewest episodes a selected snapshot has; ENSEMBLES (unset) makes select
# choose among ensembles of the seeds' snapshots at the same episode instead
# of among single snapshots; WITH_COMMITTED (unset) makes select rank the
# candidates of the committed data/selection tables beside the new ones
# (their snapshots are gone; a committed candidate that wins is the shipped
# agent; with VARIANT, the rows are tuning-VARIANT-CITY-AGENT's and a choice
# is only scored, nothing ships); AGENTS (default "bdq ddqn-hvac")
# the agents and CITIES (default "chicago merced") the cities that
# train-main trains and select chooses for; VARIANT (unset) trains, chooses and measures both agents with
# ours-VARIANT-CITY.toml and ddqn-VARIANT-CITY.toml instead; JOBS (default 2) trainings run at
# once, each on one libtorch thread; TRAIN_FLAGS (unset) more flags for every
# `octopus train` (`--transport bcvtb`: the runs committed before the API
# transport trained over BCVTB, and reproduce to the bit only over it).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh
# OCTOPUS names a frozen copy of the binaries (octopus with octopus-agents
# beside it), so that long trainings keep their code while the checkout is
# rebuilt.
if [ -z "${OCTOPUS:-}" ]; then
  cargo build --release --quiet -p octopus -p octopus-agents -p octopus-cosim
fi
octopus="${OCTOPUS:-$root/target/release/octopus}"
runs="${RUNS:-runs/experiments}"
experiments=energyplus_models/octopus_office/experiments
results=energyplus_models/octopus_office/results
shipped=energyplus_models/octopus_office/agents
main_episodes="${MAIN_EPISODES:-80}"
ddqn_episodes="${DDQN_EPISODES:-$main_episodes}"
sweep_episodes="${SWEEP_EPISODES:-24}"
read -r -a seeds <<< "${SEEDS:-0}"
read -r -a agents <<< "${AGENTS:-bdq ddqn-hvac}"
read -r -a cities <<< "${CITIES:-chicago merced}"
select_from="${SELECT_FROM:-40}"
# Weather for choosing among agents, never trained on and not the held-out
# seed the report's held-out table uses (1,000,000).
validation_seed=1000001
# A second validation weather, so that the choice does not rest on one
# weather's luck: the candidates within the limits on the first must keep
# them here too to be chosen first.
second_validation_seed=1000002
# The settings table's steps that train-settings trains and compare runs
# (besides the paper's and ours, which come from the sweep and the main runs).
settings_steps=(settings-penalty-annealed-gaussian settings-penalty-epsilon-per-branch settings-ours-epsilon-each-branch
  settings-one-rate-per-step settings-warm-start settings-warm-start-frozen settings-epsilon-scale-tenth
  settings-outdoor-minus-indoor settings-own-setpoint-trunk settings-window-unlocked settings-lockout-only
  settings-interlock settings-independent-targets)
jobs="${JOBS:-2}"
mkdir -p "$runs"
export OMP_NUM_THREADS=1

# train AGENT CONFIG EPISODES NAME: a run, resumed if it was cut short.
train() {
  local agent=$1 config=$2 episodes=$3 name=$4
  if [ -f "$runs/$name/checkpoint/state.json" ]; then
    "$octopus" train --agent "$agent" --config "$config" --episodes "$episodes" --resume "$runs/$name" --quiet \
      ${TRAIN_FLAGS:-}
  else
    "$octopus" train --agent "$agent" --config "$config" --episodes "$episodes" --out "$runs/$name" --quiet \
      ${TRAIN_FLAGS:-}
  fi > "$runs/$name.log" 2>&1
  echo "trained $name: $(tail -1 "$runs/$name.log")"
}

# in_parallel: runs the queued commands, JOBS at a time.
queue=()
in_parallel() {
  local running=0
  for command in "${queue[@]}"; do
    eval "$command" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then
      wait -n
      running=$((running - 1))
    fi
  done
  wait
  queue=()
}

# seeded CONFIG SEED: CONFIG itself for seed 0, else a copy beside the runs
# with `[agent] seed = SEED` (and its model path made absolute).
seeded() {
  local config=$1 seed=$2
  if [ "$seed" = 0 ]; then echo "$config"; return; fi
  local copy="$runs/configs/$(basename "$config" .toml)-seed$seed.toml"
  mkdir -p "$runs/configs"
  sed -e "s#^model = \"\.\./\.\./#model = \"$root/energyplus_models/octopus_office/#" \
    -e "s#^\[agent\]\$#[agent]\nseed = $seed#" "$config" > "$copy"
  echo "$copy"
}

# rank_snapshots TABLE "JANUARY_RULE_KWH JANUARY_PMV_LIMIT" "JULY_..." [SECOND "JANUARY_..." "JULY_..."]
# prints select's ranking of TABLE's snapshots as CSV, best first
# (`octopus select`, crates/results/src/select.rs, which states the rule).
rank_snapshots() {
  local args=("$1" --january "$2" --july "$3")
  [ -z "${4:-}" ] || args+=(--second "$4" --second-january "$5" --second-july "$6")
  "$octopus" select "${args[@]}"
}

# eval_snapshot SNAPSHOT CONFIG CITY PERIOD SEED: one line of select's
# tables, the snapshot greedy on that validation weather.
eval_snapshot() {
  local snapshot=$1 config=$2 city=$3 period=$4 seed=$5 episodes
  episodes=$((10#${snapshot##*episode-}))
  rm -rf "$runs/select/eval-$city"
  "$octopus" eval --checkpoint "$snapshot" --config "$config" --weather "$city" --period "$period" \
    --weather-seed "$seed" --json --out "$runs/select/eval-$city" < /dev/null | tail -1 |
    jq -r --arg run "$(basename "$(dirname "$(dirname "$snapshot")")")" --arg episodes "$episodes" \
      --arg period "$period" \
      '[$run, $episodes, $period, .energy_kwh, .pmv.violation_rate, .illuminance.violation_rate,
        .co2.violation_rate] | @csv'
}

# ensembles CITY-AGENT: with ENSEMBLES set, select's candidates are
# ensembles, one per kept episode that every seed's run has: the seeds'
# snapshots at that episode, in CITY-AGENT-ensemble/snapshots/episode-N;
# select's tables and choice then go to CITY-AGENT-ensemble/ too.
ensembles() {
  local name=$1 snapshot episode members
  rm -rf "$runs/$name-ensemble"
  for snapshot in "$runs/$name"/snapshots/episode-*; do
    episode=$(basename "$snapshot")
    members=()
    for run in "$runs/$name" "$runs/$name"-seed*; do
      [ -d "$run/snapshots" ] || continue
      [ -f "$run/snapshots/$episode/state.json" ] || continue 2
      members+=("$run/snapshots/$episode")
    done
    "$octopus" ensemble --out "$runs/$name-ensemble/snapshots/$episode" "${members[@]}" > /dev/null
  done
}

# select_city CITY: select's work for one city (see there).
select_city() {
  local city=$1 limits=() second_limits=() period agent config table second snapshot episodes rule ranking chosen
  local run score seed header candidates home
  for period in january july; do
    for seed in "$validation_seed" "$second_validation_seed"; do
      rm -rf "$runs/select/$city-$period-$seed"
      rule=$("$octopus" compare --config "$experiments/main/ours-$city.toml" --weather "$city" --period "$period" \
        --weather-seed "$seed" --out "$runs/select/$city-$period-$seed" --json | tail -1)
      rule=$(jq -r '"\(.["rule-based"].energy_kwh) \(.["rule-based"].pmv.violation_rate + 0.03)"' <<< "$rule")
      if [ "$seed" = "$validation_seed" ]; then limits+=("$rule"); else second_limits+=("$rule"); fi
    done
  done
  for agent in "${agents[@]}"; do
    config=$(config_of "$city" "$agent")
    home="$runs/$city-$agent"
    candidates=("$home"/snapshots/episode-* "$home"-seed*/snapshots/episode-*)
    if [ -n "${ENSEMBLES:-}" ]; then
      ensembles "$city-$agent"
      home="$runs/$city-$agent-ensemble"
      candidates=("$home"/snapshots/episode-*)
    fi
    table="$home/selection.csv"
    second="$home/selection-second.csv"
    header="run,episodes,period,energy_kwh,pmv_violation,illuminance_violation,co2_violation"
    mkdir -p "$home"
    echo "$header" > "$table"
    # With WITH_COMMITTED set, the candidates measured before, whose
    # snapshots went with earlier machines, compete beside the new ones from
    # their committed rows (both weathers'), so that seeds added later are
    # chosen among with the seeds before them.
    # A variant's committed rows are its tuning run's (tuning-VARIANT-CITY-AGENT).
    committed="$results/data/selection/${VARIANT:+tuning-$VARIANT-}$(basename "$home")"
    if [ -n "${WITH_COMMITTED:-}" ]; then
      [ -f "$committed.csv" ] || { echo "select: WITH_COMMITTED but no $committed.csv" >&2; exit 1; }
      tail -n +2 "$committed.csv" >> "$table"
    fi
    for snapshot in "${candidates[@]}"; do
      [ -f "$snapshot/state.json" ] || [ -f "$snapshot/ensemble.toml" ] || continue
      episodes=$((10#${snapshot##*episode-}))
      [ "$episodes" -ge "$select_from" ] || continue
      for period in january july; do
        eval_snapshot "$snapshot" "$config" "$city" "$period" "$validation_seed" >> "$table"
      done
    done
    ranking="$home/selection-ranking.csv"
    rank_snapshots "$table" "${limits[0]}" "${limits[1]}" > "$ranking"
    # Those within the limits on the validation weather run on the second
    # one too, and only those within them there as well are chosen first.
    echo "$header" > "$second"
    if [ -n "${WITH_COMMITTED:-}" ] && [ -f "$committed-second.csv" ]; then
      tail -n +2 "$committed-second.csv" >> "$second"
    fi
    tail -n +2 "$ranking" | while IFS=, read -r _ run episodes _ _ _ _ _ _ _ _ outside _; do
      [ "$outside" = 0.0000 ] || continue
      snapshot=$(printf '%s/%s/snapshots/episode-%04d' "$runs" "$run" "$episodes")
      # A committed candidate's second-weather rows came with its first's.
      [ -n "${WITH_COMMITTED:-}" ] && [ ! -d "$snapshot" ] && continue
      for period in january july; do
        eval_snapshot "$snapshot" "$config" "$city" "$period" "$second_validation_seed" >> "$second"
      done
    done
    rank_snapshots "$table" "${limits[0]}" "${limits[1]}" "$second" "${second_limits[0]}" "${second_limits[1]}" \
      > "$ranking"
    chosen=$(sed -n 2p "$ranking")
    [ -n "$chosen" ] || { echo "select: no snapshot from $select_from episodes on for $city-$agent" >&2; exit 1; }
    IFS=, read -r _ run episodes _ _ _ _ _ _ _ score _ <<< "$chosen"
    rm -rf "$home/selected"
    snapshot=$(printf '%s/%s/snapshots/episode-%04d' "$runs" "$run" "$episodes")
    if [ -d "$snapshot" ]; then
      cp -r "$snapshot" "$home/selected"
    elif [ -n "${VARIANT:-}" ]; then
      # A variant's choice is measured for its score; no agent of it ships.
      echo "selected $(basename "$home") ($VARIANT): $run at $episodes episodes, a committed candidate (mean energy / rule-based's $score on validation)"
      continue
    else
      # Only a committed candidate lacks its snapshot, and the committed
      # choice is the shipped agent.
      committed_choice=$(sed -n 2p "$committed-ranking.csv" | cut -d, -f2,3)
      [ "$committed_choice" = "$run,$episodes" ] ||
        { echo "select: $run at $episodes episodes was chosen but its snapshot is gone" >&2; exit 1; }
      cp -r "$shipped/$city/$agent" "$home/selected"
    fi
    echo "selected $(basename "$home"): $run at $episodes episodes (mean energy / rule-based's $score on validation)"
  done
  rm -rf "$runs/select/eval-$city"
}

# config_of CITY AGENT: the configuration AGENT (bdq or ddqn-hvac) trains
# and runs with in CITY.
config_of() {
  local folder=main variant=${VARIANT:+-$VARIANT}
  [ -z "$variant" ] || folder=tuning
  if [ "$2" = ddqn-hvac ]; then echo "$experiments/$folder/ddqn$variant-$1.toml"; else echo "$experiments/$folder/ours$variant-$1.toml"; fi
}

# The agent of CITY-AGENT that compare and ship use: the one select chose,
# else the run's last checkpoint.
agent_of() {
  if [ -d "$runs/$1/selected" ]; then echo "$runs/$1/selected"; else echo "$runs/$1/checkpoint"; fi
}

case "${1:-}" in
  train-main)
    for seed in "${seeds[@]}"; do
      suffix=""
      # Seed 0's run is CITY-AGENT whatever SEEDS lists, so that SEEDS="4 5"
      # adds seeds beside the runs already there instead of resuming seed 0's.
      [ "$seed" = 0 ] || suffix="-seed$seed"
      for city in "${cities[@]}"; do
        for agent in "${agents[@]}"; do
          episodes=$main_episodes
          [ "$agent" = bdq ] || episodes=$ddqn_episodes
          queue+=("train $agent $(seeded "$(config_of "$city" "$agent")" "$seed") $episodes $city-$agent$suffix")
        done
      done
    done
    in_parallel
    ;;
  select)
    # Early stopping and the choice among seeds, the same for both agents:
    # every kept snapshot from SELECT_FROM episodes on, of every seed's run,
    # runs greedily on the validation weather in January and July. The
    # chosen one meets the target's comfort limits in both months (PMV
    # violation at most rule-based's + 3 points, illuminance and CO2 at
    # most 2 %), keeps them on a second validation weather too (rule-based's
    # there plus 3 points), and has the lowest mean energy relative to
    # rule-based on the first; when none meets them, the one nearest to them
    # (candidates outside the limits on the first do not run on the second).
    # It is copied to CITY-AGENT/selected/, which compare and ship then use,
    # and every candidate's runs go to CITY-AGENT/selection.csv (the second
    # weather's to selection-second.csv) and the ranking to
    # CITY-AGENT/selection-ranking.csv.
    mkdir -p "$runs/select"
    pids=()
    for city in "${cities[@]}"; do
      select_city "$city" &
      pids+=($!)
    done
    for pid in "${pids[@]}"; do wait "$pid"; done
    ;;
  train-settings)
    for name in "${settings_steps[@]}"; do
      queue+=("train bdq $experiments/tried/$name.toml $main_episodes $name")
    done
    in_parallel
    ;;
  train-sweep)
    for name in ablation-h ablation-hl ablation-hlb rho-1-1-1-1 rho-5-1-1-1 rho-10-1-1-1 rho-2-5-1-1 paper-chicago; do
      queue+=("train bdq $experiments/sweeps/$name.toml $sweep_episodes $name")
    done
    in_parallel
    ;;
  seeds)
    # How much the seed alone moves each agent: every seed's last agent,
    # greedy on the unperturbed TMY3, both months.
    mkdir -p "$runs/select"
    table="$runs/seeds.csv"
    previous=$(mktemp)
    if [ -f "$table" ]; then cp "$table" "$previous"; fi
    echo "city,agent,run,seed,episodes,period,energy_kwh,hvac_kwh,lights_kwh,pmv_violation,illuminance_violation,co2_violation" > "$table"
    # A run without a checkpoint here (rebuilt by restore, or gone with an
    # earlier machine) cannot run again: its rows stay as they were measured
    # until a run of that name is measured anew.
    tail -n +2 "$previous" | while IFS= read -r row; do
      run=$(cut -d, -f3 <<< "$row" | tr -d '"')
      if [ ! -f "$runs/$run/checkpoint/state.json" ]; then echo "$row"; fi
    done >> "$table"
    rm -f "$previous"
    for city in chicago merced; do
      for agent in bdq ddqn-hvac; do
        config=$(config_of "$city" "$agent")
        for run in "$runs/$city-$agent" "$runs/$city-$agent"-seed*; do
          [ -f "$run/checkpoint/state.json" ] || continue
          for period in january july; do
            rm -rf "$runs/select/seeds-eval"
            "$octopus" eval --checkpoint "$run/checkpoint" --config "$config" --weather "$city" --period "$period" \
              --json --out "$runs/select/seeds-eval" | tail -1 |
              jq -r --arg city "$city" --arg agent "$agent" --arg run "$(basename "$run")" --arg period "$period" \
                --argjson state "$(cat "$run/checkpoint/state.json")" \
                '[$city, $agent, $run, $state.hyperparameters.seed, $state.episodes, $period, .energy_kwh, .hvac_kwh,
                  .lights_kwh, .pmv.violation_rate, .illuminance.violation_rate, .co2.violation_rate] | @csv' >> "$table"
          done
        done
      done
    done
    rm -rf "$runs/select/seeds-eval"
    ;;
  ensembles)
    # The ensembles of the results notes, both agents alike: for each city
    # and agent, the eight seeds' last agents and the ensemble that
    # `ENSEMBLES=1 select` chose, greedy on the TMY3 and on the held-out
    # weather (runs/ensembles.csv).
    # Rows of the cities and agents not measured now stay as they were.
    table="$runs/ensembles.csv"
    previous=$(mktemp)
    if [ -f "$table" ]; then cp "$table" "$previous"; fi
    echo "city,agent,rule,episodes,weather_seed,period,energy_kwh,hvac_kwh,lights_kwh,pmv_violation,illuminance_violation,co2_violation" > "$table"
    tail -n +2 "$previous" | while IFS= read -r row; do
      IFS=, read -r city agent _ <<< "$(tr -d '"' <<< "$row")"
      [[ " ${cities[*]} " == *" $city "* && " ${agents[*]} " == *" $agent "* ]] || echo "$row"
    done >> "$table"
    rm -f "$previous"
    for city in "${cities[@]}"; do
      for agent in "${agents[@]}"; do
        home="$runs/$city-$agent-ensemble"
        [ -f "$home/selected/ensemble.toml" ] || { echo "ensembles: run ENSEMBLES=1 select for $city-$agent first" >&2; exit 1; }
        last=$(find "$home/snapshots" -mindepth 1 -maxdepth 1 -name 'episode-*' | sort | tail -1)
        chosen=$(sed -n 2p "$home/selection-ranking.csv" | cut -d, -f3)
        for rule in last chosen; do
          if [ "$rule" = last ]; then ensemble=$last; episodes=$((10#${last##*episode-})); else ensemble="$home/selected"; episodes=$chosen; fi
          for seed in "" 1000000; do
            for period in january july; do
              rm -rf "$runs/select/ensembles-eval"
              "$octopus" eval --checkpoint "$ensemble" --config "$(config_of "$city" "$agent")" --weather "$city" \
                --period "$period" ${seed:+--weather-seed "$seed"} --json --out "$runs/select/ensembles-eval" |
                tail -1 | jq -r --arg city "$city" --arg agent "$agent" --arg rule "$rule" --arg episodes "$episodes" \
                  --arg seed "$seed" --arg period "$period" \
                  '[$city, $agent, $rule, $episodes, $seed, $period, .energy_kwh, .hvac_kwh, .lights_kwh,
                    .pmv.violation_rate, .illuminance.violation_rate, .co2.violation_rate] | @csv' >> "$table"
            done
          done
        done
      done
    done
    rm -rf "$runs/select/ensembles-eval"
    ;;
  compare)
    # A comparison folder is the script's own: a rerun replaces it.
    # main_case CITY PERIOD OUT [ARGS]: both agents of CITY beside the baselines.
    main_case() {
      local city=$1 period=$2 out=$3
      shift 3
      rm -rf "$out"
      # Over BCVTB, as the committed comparisons were made: the API's
      # outputs agree with its text to 1e-13, not to the last digit.
      "$octopus" compare --transport bcvtb --bdq "$(agent_of "$city-bdq")" --ddqn "$(agent_of "$city-ddqn-hvac")" \
        --config "$experiments/main/ours-$city.toml" --weather "$city" --period "$period" --out "$out" "$@"
    }
    for city in chicago merced; do
      for period in january july; do
        main_case "$city" "$period" "$runs/main-$city-$period" --json | tail -1 > "$runs/main-$city-$period.json"
        # The same case on weather no agent trained on (training seeds stay below 1,000,000).
        main_case "$city" "$period" "$runs/heldout-$city-$period" --weather-seed 1000000 > /dev/null
      done
    done
    # The sweep's rows on Chicago; H+L+B+W and rho (2, 3, 1, 1) are the main agent.
    for name in ablation-h ablation-hl ablation-hlb rho-1-1-1-1 rho-5-1-1-1 rho-10-1-1-1 rho-2-5-1-1 paper-chicago \
        "${settings_steps[@]}"; do
      [ -d "$runs/$name/checkpoint" ] || continue
      label=$name
      [ "$name" = paper-chicago ] && label=settings-paper
      for period in january july; do
        rm -rf "$runs/sweep/$label-$period"
        for config in "$experiments"/{sweeps,tried}/"$name.toml"; do [ -f "$config" ] && break; done
        "$octopus" compare --bdq "$runs/$name/checkpoint" --config "$config" --weather chicago \
          --period "$period" --out "$runs/sweep/$label-$period" > /dev/null
      done
    done
    ;;
  report)
    sweep=()
    for period in january july; do
      for name in ablation-h ablation-hl ablation-hlb; do sweep+=("$runs/sweep/$name-$period"); done
      for link in ablation-hlbw rho-2-3-1-1 settings-ours; do
        rm -rf "$runs/sweep/$link-$period"
        cp -r "$runs/main-chicago-$period" "$runs/sweep/$link-$period"
        rm -rf "$runs/sweep/$link-$period/setback" "$runs/sweep/$link-$period/ddqn-hvac"
      done
      sweep+=("$runs/sweep/ablation-hlbw-$period")
      for name in rho-1-1-1-1 rho-5-1-1-1 rho-10-1-1-1 rho-2-3-1-1 rho-2-5-1-1; do
        sweep+=("$runs/sweep/$name-$period")
      done
      # The settings table, the paper's first and ours last; the steps
      # between are there when they were run (and previous-ours when a
      # comparison of an earlier agent was put beside them).
      for name in settings-paper settings-previous-ours settings-penalty-annealed-gaussian \
          settings-penalty-epsilon-per-branch settings-ours-epsilon-each-branch settings-one-rate-per-step settings-ours \
          settings-epsilon-scale-tenth settings-outdoor-minus-indoor settings-own-setpoint-trunk settings-warm-start \
          settings-warm-start-frozen settings-window-unlocked settings-lockout-only settings-interlock \
          settings-independent-targets; do
        [ -d "$runs/sweep/$name-$period" ] && sweep+=("$runs/sweep/$name-$period")
      done
    done
    cases=("$runs"/main-{chicago,merced}-{january,july} "$runs"/heldout-{chicago,merced}-{january,july})
    # What the report reads, small enough to commit: every training run's
    # episodes.csv, select's tables, every comparison's summaries and the
    # main cases' daily energy. The README is then written from this data
    # alone, so that it can be checked against what is committed.
    # The January question's tables are written there by scripts/budget.sh,
    # not from RUNS: they stay.
    kept=$(mktemp -d)
    for file in budget.csv branches.csv; do
      [ -f "$results/data/$file" ] && cp "$results/data/$file" "$kept/"
    done
    rm -rf "$results/data"
    mkdir -p "$results/data/training" "$results/data/comparisons"
    cp "$kept"/*.csv "$results/data/" 2>/dev/null || true
    rm -rf "$kept"
    [ -f "$runs/seeds.csv" ] && cp "$runs/seeds.csv" "$results/data/seeds.csv"
    [ -f "$runs/ensembles.csv" ] && cp "$runs/ensembles.csv" "$results/data/ensembles.csv"
    [ -f "$runs/ceiling.csv" ] && cp "$runs/ceiling.csv" "$results/data/ceiling.csv"
    for run in "$runs"/{chicago,merced}-{bdq,ddqn-hvac} "$runs"/{chicago,merced}-{bdq,ddqn-hvac}-seed* \
        "$runs"/{chicago,merced}-{bdq,ddqn-hvac}-ensemble "$runs"/retrained-* "$runs"/before-* \
        "$runs"/tuning-* "$runs"/ablation-* "$runs"/rho-* "$runs"/settings-* "$runs/paper-chicago"; do
      [ -f "$run/episodes.csv" ] && cp "$run/episodes.csv" "$results/data/training/$(basename "$run").csv"
      if [ -f "$run/selection.csv" ]; then
        mkdir -p "$results/data/selection"
        cp "$run/selection.csv" "$results/data/selection/$(basename "$run").csv"
        cp "$run/selection-ranking.csv" "$results/data/selection/$(basename "$run")-ranking.csv"
        if [ -f "$run/selection-second.csv" ]; then
          cp "$run/selection-second.csv" "$results/data/selection/$(basename "$run")-second.csv"
        fi
      fi
    done
    for comparison in "${cases[@]}" "${sweep[@]}"; do
      target="$results/data/comparisons/$(basename "$comparison")"
      for summary in "$comparison"/*/summary.json; do
        mkdir -p "$target"
        cp "$summary" "$target/$(basename "$(dirname "$summary")").json"
      done
      # Energy per calendar day (`octopus report --daily`).
      case "$(basename "$comparison")" in
        main-*) "$octopus" report --daily "$comparison" > "$target/daily.csv" ;;
      esac
    done
    "$octopus" report "$results/data" --template "$results/README.template.md" --out "$results" --update README.md \
      --update "$results/january.md" \
      --update "$results/kpis.md"
    # The report's estimators, checked against rliable's on the same seeds.
    scripts/check-stats.sh
    ;;
  restore)
    # Run folders do not outlive a session's machine; what the report rests
    # on is committed under results/data. This puts it back in RUNS, never
    # over what RUNS holds: each training run's episodes, selection and kind
    # (its checkpoint is gone, so compare, seeds and select pass it by), the
    # sweep's comparisons as summaries without steps, seeds.csv and
    # ceiling.csv, and the shipped agents as CITY-AGENT/selected, so that
    # compare and report run again beside whatever is trained anew.
    data="$results/data"
    for episodes in "$data"/training/*.csv; do
      name=$(basename "$episodes" .csv)
      # select may have made the folder already (its tables and choice).
      [ -e "$runs/$name/episodes.csv" ] && continue
      mkdir -p "$runs/$name"
      cp "$episodes" "$runs/$name/episodes.csv"
      case "$name" in *ddqn-hvac*) echo ddqn-hvac ;; *) echo bdq ;; esac > "$runs/$name/kind"
      if [ -f "$data/selection/$name-ranking.csv" ] && [ ! -e "$runs/$name/selection-ranking.csv" ]; then
        cp "$data/selection/$name.csv" "$runs/$name/selection.csv"
        cp "$data/selection/$name-ranking.csv" "$runs/$name/selection-ranking.csv"
        if [ -f "$data/selection/$name-second.csv" ]; then
          cp "$data/selection/$name-second.csv" "$runs/$name/selection-second.csv"
        fi
      fi
    done
    for comparison in "$data"/comparisons/*; do
      name=$(basename "$comparison")
      case "$name" in main-* | heldout-*) continue ;; esac # compare remakes them, steps and all
      [ -e "$runs/sweep/$name" ] && continue
      for summary in "$comparison"/*.json; do
        mkdir -p "$runs/sweep/$name/$(basename "$summary" .json)"
        cp "$summary" "$runs/sweep/$name/$(basename "$summary" .json)/summary.json"
      done
    done
    # Choices without a training run of their own: the ensembles', and a
    # tuning candidate's over its snapshots (its run is a main one now).
    for ranking in "$data"/selection/*-ranking.csv; do
      [ -f "$ranking" ] || continue
      name=$(basename "$ranking" -ranking.csv)
      [ -f "$data/training/$name.csv" ] && continue
      [ -e "$runs/$name" ] && continue
      mkdir -p "$runs/$name"
      cp "$ranking" "$runs/$name/selection-ranking.csv"
      cp "$data/selection/$name.csv" "$runs/$name/selection.csv"
      if [ -f "$data/selection/$name-second.csv" ]; then cp "$data/selection/$name-second.csv" "$runs/$name/selection-second.csv"; fi
    done
    for table in seeds.csv ceiling.csv ensembles.csv; do
      if [ -f "$data/$table" ] && [ ! -e "$runs/$table" ]; then cp "$data/$table" "$runs/$table"; fi
    done
    for city in chicago merced; do
      for agent in bdq ddqn-hvac; do
        if [ ! -e "$runs/$city-$agent/selected" ] && [ ! -e "$runs/$city-$agent/checkpoint" ]; then
          mkdir -p "$runs/$city-$agent"
          cp -r "$shipped/$city/$agent" "$runs/$city-$agent/selected"
        fi
      done
    done
    ;;
  ship)
    for city in chicago merced; do
      for agent in bdq ddqn-hvac; do
        target="$shipped/$city/$agent"
        rm -rf "$target"
        mkdir -p "$target"
        cp "$(agent_of "$city-$agent")/"{state.json,online.ot,target.ot} "$target/"
      done
    done
    ;;
  ceiling)
    # The most the subsystems DDQN-HVAC leaves alone could add to its
    # setpoints, each on a rule that a practitioner would run: the window
    # an eighth (or a sixteenth, a quarter, a half) open on the mixed-mode
    # lockout, alone, with the 1 K interlock above the heating setpoint,
    # with the window contact that drops the heating setpoint to 15 °C
    # while it is open, and with the contact through a heating season (shut
    # while the last 24 hours averaged under 15 °C); the lights dimmed with
    # the daylight to 520 lux behind a blind at 90° (open). DDQN-HVAC cannot
    # run with the blind held open (its state has only ever seen it closed,
    # and it then heats a January with twice the energy), so the blind and
    # daylight rows are the setback's.
    table="$runs/ceiling.csv"
    echo "city,period,controller,rules,energy_kwh,hvac_kwh,lights_kwh,pmv_violation,illuminance_violation" > "$table"
    ceiling_row() {
      local city=$1 period=$2 controller=$3 rules=$4
      shift 4
      local flags=(--controller "$controller")
      [ "$controller" = ddqn-hvac ] &&
        flags+=(--checkpoint "$shipped/$city/ddqn-hvac")
      rm -rf "$runs/ceiling/run"
      "$octopus" run "${flags[@]}" --weather "$city" --period "$period" --json --out "$runs/ceiling/run" "$@" |
        tail -1 | jq -r --arg case "$city,$period,$controller,$rules" \
          '"\($case),\(.energy_kwh),\(.hvac_kwh),\(.lights_kwh),\(.pmv.violation_rate),\(.illuminance.violation_rate)"' \
          >> "$table"
    }
    mkdir -p "$runs/ceiling"
    for city in chicago merced; do
      for period in january july; do
        for controller in ddqn-hvac setback; do
          ceiling_row "$city" "$period" "$controller" none
          for opening in 0.0625 0.125 0.25 0.5; do
            ceiling_row "$city" "$period" "$controller" "window $opening lockout" \
              --set "window_opening=$opening" --window-lockout 15
            ceiling_row "$city" "$period" "$controller" "window $opening lockout margin 1" \
              --set "window_opening=$opening" --window-lockout 15 --window-lockout-margin 1
            ceiling_row "$city" "$period" "$controller" "window $opening lockout contact 15" \
              --set "window_opening=$opening" --window-lockout 15 --window-contact 15
            ceiling_row "$city" "$period" "$controller" "window $opening lockout contact 15 season 15" \
              --set "window_opening=$opening" --window-lockout 15 --window-contact 15 --window-lockout-season 15
          done
        done
        ceiling_row "$city" "$period" setback "daylight 520 blind 90" --daylight-dimming 520 --set slat_angle=90
        ceiling_row "$city" "$period" setback "daylight 520 blind 90 window 0.125 lockout margin 1" \
          --daylight-dimming 520 --set slat_angle=90 --set window_opening=0.125 --window-lockout 15 \
          --window-lockout-margin 1
        ceiling_row "$city" "$period" setback "daylight 520 blind 90 window 0.25 lockout contact 15" \
          --daylight-dimming 520 --set slat_angle=90 --set window_opening=0.25 --window-lockout 15 --window-contact 15
      done
    done
    rm -rf "$runs/ceiling"
    column -s, -t < "$table"
    ;;
  *)
    sed -n '2,22p' "$0" >&2
    exit 2
    ;;
esac
