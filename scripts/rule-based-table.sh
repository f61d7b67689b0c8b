#!/usr/bin/env bash
# The paper's table row of the rule-based baseline for each model given (a
# model description, default the bundled office and its literal variant),
# in every bundled weather for January and July, as a Markdown table.
#   scripts/rule-based-table.sh [MODEL.toml ...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
scripts/setup.sh > /dev/null
cargo build --release --quiet -p octopus -p octopus-cosim
models=("$@")
[ ${#models[@]} -gt 0 ] || models=(energyplus_models/octopus_office/octopus_office_literal.toml energyplus_models/octopus_office/octopus_office.toml)
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
cat > "$scratch/row.py" <<'PY'
import json, sys
s = json.loads(sys.stdin.read().strip().splitlines()[-1])
def stats(key, form):
    m = s[key]
    return f"{m['mean']:{form}} / {m['std']:{form}} / {100 * m['violation_rate']:.1f} %"
print(f"| {s['model']} | {sys.argv[1]} | {sys.argv[2]} | {stats('pmv', '.2f')} | {stats('illuminance', '.0f')} "
      f"| {stats('co2', '.0f')} | {s['energy_kwh']:.1f} ({s['hvac_kwh']:.1f}, {s['lights_kwh']:.1f}) |")
PY
echo "| model | weather | month | PMV mean / std / violation | illuminance mean / std / violation (lux) | CO2 mean / std / violation (ppm) | energy kWh (HVAC, lights) |"
echo "|---|---|---|---|---|---|---|"
n=0
for model in "${models[@]}"; do
  n=$((n + 1))
  for weather in chicago merced tucson; do
    for period in january july; do
      target/release/octopus run --model "$model" --weather "$weather" --period "$period" --json \
        --out "$scratch/$n-$weather-$period" |
        .venv/bin/python3 "$scratch/row.py" "$weather" "$period"
    done
  done
done
