"""The main table's statistics over seeds, computed by rliable (Agarwal et
al., NeurIPS 2021) from the committed data, for `octopus report`'s own
estimators to be checked against (crates/octopus/tests/stats_rliable.rs).

    scripts/check-stats.sh   (makes a venv with rliable, then runs this)

Scores are BDQ's and DDQN-HVAC's per-seed saving against rule-based in
each case, 1 - energy / rule-based's energy, one column per case. It writes
results/data/rliable.csv: statistic, agent, point, low, high.
"""

import csv
import json
import re
import sys
from pathlib import Path

import numpy as np
from rliable import library as rly
from rliable import metrics

data = Path(sys.argv[1] if len(sys.argv) > 1 else "energyplus_models/octopus_office/results/data")
cases = [(city, period) for city in ("chicago", "merced") for period in ("january", "july")]


def main_run(run, city, agent):
    return re.fullmatch(rf"{city}-{agent}(-seed\d+)?", run) is not None


with open(data / "seeds.csv", newline="") as f:
    rows = list(csv.DictReader(f))

scores = {}
for agent in ("bdq", "ddqn-hvac"):
    columns = []
    for city, period in cases:
        rule_based = json.loads((data / "comparisons" / f"main-{city}-{period}" / "rule-based.json").read_text())
        energies = [
            float(r["energy_kwh"])
            for r in sorted(rows, key=lambda r: int(r["seed"]))
            if r["city"] == city and r["period"] == period and main_run(r["run"], city, agent)
        ]
        columns.append([1.0 - e / rule_based["energy_kwh"] for e in energies])
    if len({len(c) for c in columns}) != 1:
        sys.exit(f"{agent}: the cases have different numbers of seeds, {[len(c) for c in columns]}")
    scores[agent] = np.array(columns).T  # (seeds, cases)

reps = 50_000
point, interval = rly.get_interval_estimates(
    scores, lambda x: np.array([metrics.aggregate_mean(x), metrics.aggregate_iqm(x)]), reps=reps
)
poi_point, poi_interval = rly.get_interval_estimates(
    {"bdq,ddqn-hvac": (scores["bdq"], scores["ddqn-hvac"])}, metrics.probability_of_improvement, reps=reps
)

out = data / "rliable.csv"
with open(out, "w", newline="") as f:
    writer = csv.writer(f, lineterminator="\n")
    writer.writerow(["statistic", "agent", "point", "low", "high"])
    for agent in scores:
        for k, statistic in enumerate(["mean_saving_vs_rule_based", "iqm_saving_vs_rule_based"]):
            writer.writerow([statistic, agent, f"{point[agent][k]:.6f}", f"{interval[agent][0][k]:.6f}",
                             f"{interval[agent][1][k]:.6f}"])
    key = "bdq,ddqn-hvac"
    writer.writerow(["probability_of_improvement", "bdq", f"{float(np.ravel(poi_point[key])[0]):.6f}",
                     f"{float(np.ravel(poi_interval[key][0])[0]):.6f}", f"{float(np.ravel(poi_interval[key][1])[0]):.6f}"])
print(f"check-stats: {out} ({scores['bdq'].shape[0]} seeds per case, {reps} bootstrap resamples)")
