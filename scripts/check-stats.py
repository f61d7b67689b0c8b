"""The main table's statistics over seeds, computed by rliable (Agarwal et
al., NeurIPS 2021) from the committed data, for `octopus report`'s own
estimators to be checked against (crates/octopus/tests/stats_rliable.rs).

    scripts/check-stats.sh   (makes a venv with rliable, then runs this)

Scores are BDQ's and DDQN-HVAC's per-seed saving against rule-based in
each case, 1 - energy / rule-based's energy, one column per case; the
savings against the setback and against DDQN-HVAC (both agents' seeds
resampled, each case and agent a stratum of its own) are functions of the
two agents' energies. It writes results/data/rliable.csv: statistic (a
per-case one named STATISTIC@CITY-PERIOD), agent, point, low, high.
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

def baseline(city, period, name):
    return json.loads((data / "comparisons" / f"main-{city}-{period}" / f"{name}.json").read_text())["energy_kwh"]


rule_based = np.array([baseline(city, period, "rule-based") for city, period in cases])
setback = np.array([baseline(city, period, "setback") for city, period in cases])
scores, energy = {}, {}
for agent in ("bdq", "ddqn-hvac"):
    columns = []
    for city, period in cases:
        columns.append([
            float(r["energy_kwh"])
            for r in sorted(rows, key=lambda r: int(r["seed"]))
            if r["city"] == city and r["period"] == period and main_run(r["run"], city, agent)
        ])
    if len({len(c) for c in columns}) != 1:
        sys.exit(f"{agent}: the cases have different numbers of seeds, {[len(c) for c in columns]}")
    energy[agent] = np.array(columns).T  # (seeds, cases)
    scores[agent] = 1.0 - energy[agent] / rule_based

reps = 50_000
point, interval = rly.get_interval_estimates(
    scores, lambda x: np.array([metrics.aggregate_mean(x), metrics.aggregate_iqm(x)]), reps=reps
)
poi_point, poi_interval = rly.get_interval_estimates(
    {"bdq,ddqn-hvac": (scores["bdq"], scores["ddqn-hvac"])}, metrics.probability_of_improvement, reps=reps
)

# Per case, then over cases: the saving of the seeds' mean energy against
# a constant baseline, and against DDQN-HVAC's seeds' mean.
def per_case_vs(constant):
    return lambda x: 1.0 - x.mean(axis=0) / constant


def per_case_vs_ddqn(x, y):
    return 1.0 - x.mean(axis=0) / y.mean(axis=0)


bdq = {"bdq": energy["bdq"]}
vs_rule_based = rly.get_interval_estimates(bdq, per_case_vs(rule_based), reps=reps)
vs_setback = rly.get_interval_estimates(bdq, per_case_vs(setback), reps=reps)
setback_mean = rly.get_interval_estimates(
    bdq, lambda x: np.array([per_case_vs(setback)(x).mean(), metrics.aggregate_iqm(1.0 - x / setback)]), reps=reps
)
pair = {"bdq,ddqn-hvac": (energy["bdq"], energy["ddqn-hvac"])}
vs_ddqn = rly.get_interval_estimates(pair, per_case_vs_ddqn, reps=reps)
ddqn_mean = rly.get_interval_estimates(pair, lambda x, y: np.array([per_case_vs_ddqn(x, y).mean()]), reps=reps)

out = data / "rliable.csv"
with open(out, "w", newline="") as f:
    writer = csv.writer(f, lineterminator="\n")
    writer.writerow(["statistic", "agent", "point", "low", "high"])

    def row(statistic, estimate, key, k):
        point, interval = estimate
        values = [np.ravel(point[key])[k], np.ravel(interval[key][0])[k], np.ravel(interval[key][1])[k]]
        writer.writerow([statistic, "bdq", *(f"{float(v):.6f}" for v in values)])

    row("mean_saving_vs_setback", setback_mean, "bdq", 0)
    row("iqm_saving_vs_setback", setback_mean, "bdq", 1)
    row("mean_saving_vs_ddqn_hvac", ddqn_mean, "bdq,ddqn-hvac", 0)
    for k, (city, period) in enumerate(cases):
        row(f"saving_vs_rule_based@{city}-{period}", vs_rule_based, "bdq", k)
        row(f"saving_vs_setback@{city}-{period}", vs_setback, "bdq", k)
        row(f"saving_vs_ddqn_hvac@{city}-{period}", vs_ddqn, "bdq,ddqn-hvac", k)
    for agent in scores:
        for k, statistic in enumerate(["mean_saving_vs_rule_based", "iqm_saving_vs_rule_based"]):
            writer.writerow([statistic, agent, f"{point[agent][k]:.6f}", f"{interval[agent][0][k]:.6f}",
                             f"{interval[agent][1][k]:.6f}"])
    key = "bdq,ddqn-hvac"
    writer.writerow(["probability_of_improvement", "bdq", f"{float(np.ravel(poi_point[key])[0]):.6f}",
                     f"{float(np.ravel(poi_interval[key][0])[0]):.6f}", f"{float(np.ravel(poi_interval[key][1])[0]):.6f}"])
print(f"check-stats: {out} ({scores['bdq'].shape[0]} seeds per case, {reps} bootstrap resamples)")
