//! The January question: where BDQ's energy goes that DDQN-HVAC's does not,
//! and whether the gap closes with more training.
//!
//! - The energy breakdown reads the main comparisons' summaries (heating,
//!   cooling, fans and lights of each controller).
//! - The branch swap reads `branches.csv` (`scripts/budget.sh branches`):
//!   BDQ greedy as it is and with its lighting, blind and window branches
//!   handed to the rule book, one at a time and all three.
//! - The budget curve reads `budget.csv` (`scripts/budget.sh eval`): every
//!   run's snapshot each 20 episodes, greedy on the TMY3, and judges it by
//!   the rule committed before the runs finished
//!   (`experiments/budget/README.md`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use serde::Deserialize;

use super::seeds::{capitalised, SeedRow};
use super::{paper, Comparison, RunSummary};
use crate::stats::{mean, mean_saving_over_cases, stratified_bootstrap, Interval, BOOTSTRAP_REPS, BOOTSTRAP_SEED};

/// One row of `budget.csv`: a snapshot greedy on one TMY3 month.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct BudgetRow {
    pub city: String,
    pub agent: String,
    pub run: String,
    pub seed: u64,
    pub episodes: u64,
    pub period: String,
    pub energy_kwh: f64,
    pub hvac_kwh: f64,
    pub lights_kwh: f64,
    pub pmv_violation: f64,
    pub illuminance_violation: f64,
    pub co2_violation: f64,
    pub heating_kwh: f64,
    pub cooling_kwh: f64,
    pub fans_kwh: f64,
}

impl BudgetRow {
    /// The columns `seeds.csv` has too, as it has them.
    pub fn as_seed_row(&self) -> SeedRow {
        SeedRow {
            city: self.city.clone(),
            agent: self.agent.clone(),
            run: self.run.clone(),
            seed: self.seed,
            episodes: self.episodes,
            period: self.period.clone(),
            energy_kwh: self.energy_kwh,
            hvac_kwh: self.hvac_kwh,
            lights_kwh: self.lights_kwh,
            pmv_violation: self.pmv_violation,
            illuminance_violation: self.illuminance_violation,
            co2_violation: self.co2_violation,
        }
    }
}

/// One row of `branches.csv`: a BDQ agent greedy on one TMY3 month with
/// the branches in `ruled` handed to the rule book ("none", a branch, or
/// several joined by commas).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct BranchRow {
    pub city: String,
    /// "shipped" or "last" (a seed's agent after the main budget).
    pub source: String,
    pub run: String,
    pub seed: u64,
    pub episodes: u64,
    pub period: String,
    pub ruled: String,
    pub energy_kwh: f64,
    pub hvac_kwh: f64,
    pub lights_kwh: f64,
    pub heating_kwh: f64,
    pub cooling_kwh: f64,
    pub fans_kwh: f64,
    pub pmv_violation: f64,
    pub illuminance_violation: f64,
    pub co2_violation: f64,
}

/// A CSV file's rows; none when the file is not there (a study not run yet).
pub fn read_optional<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    csv::Reader::from_path(path)
        .and_then(|mut reader| reader.deserialize().collect::<Result<Vec<T>, _>>())
        .map_err(Error::table(path))
}

/// The main cases' chosen agents and baselines, energy by end use (one
/// cell per controller: heating / cooling / fans / lights, kWh), with
/// BDQ's difference to DDQN-HVAC in each part. A summary written before
/// the breakdown was measured shows dashes for the HVAC's parts.
pub fn breakdown_table(text: &mut String, main: &[Comparison]) {
    const CONTROLLERS: [&str; 4] = ["rule-based", "setback", "ddqn-hvac", "bdq"];
    let _ = writeln!(
        text,
        "| case | rule-based | setback | DDQN-HVAC | BDQ | BDQ − DDQN-HVAC |\n|---|---|---|---|---|---|"
    );
    let parts = |s: &RunSummary| [s.heating_kwh, s.cooling_kwh, s.fans_kwh, Some(s.lights_kwh)];
    let cell = |parts: [Option<f64>; 4], signed: bool| {
        parts
            .map(|x| match x {
                // Half a kWh either way is no difference, not "-0".
                Some(x) if signed && x.abs() < 0.5 => "0".to_owned(),
                Some(x) if signed => format!("{x:+.0}"),
                Some(x) => format!("{x:.0}"),
                None => "–".to_owned(),
            })
            .join(" / ")
    };
    for comparison in main {
        let _ = write!(text, "| {} |", comparison.label());
        for name in CONTROLLERS {
            let shown = comparison.get(name).map_or("–".to_owned(), |run| cell(parts(&run.summary), false));
            let _ = write!(text, " {shown} |");
        }
        let difference = match (comparison.get("bdq"), comparison.get("ddqn-hvac")) {
            (Some(bdq), Some(ddqn)) => {
                let (b, d) = (parts(&bdq.summary), parts(&ddqn.summary));
                cell(std::array::from_fn(|i| Some(b[i]? - d[i]?)), true)
            }
            _ => "–".to_owned(),
        };
        let _ = writeln!(text, " {difference} |");
    }
}

/// The branch hand-overs, in the table's order.
pub const RULED: [(&str, &str); 4] =
    [("lighting", "lighting"), ("blind", "blind"), ("window", "window"), ("lighting,blind,window", "all three")];

/// What handing a branch to the rule book changes in BDQ's energy, per
/// case: for the shipped agent, and for the seeds' last agents the mean
/// change with its 95 % interval over seeds. DDQN-HVAC's energy stands
/// beside it (the shipped agent's beside the shipped BDQ, from the main
/// comparisons; the last agents' mean beside the last agents), so that
/// the gap a branch would explain can be read off.
pub fn branch_table(text: &mut String, rows: &[BranchRow], seeds: &[SeedRow], main: &[Comparison]) {
    if rows.is_empty() {
        let _ = writeln!(text, "*Not measured yet: `scripts/budget.sh branches` writes `data/branches.csv`.*");
        return;
    }
    let _ = write!(text, "| case | BDQ agents | BDQ kWh (heating) |");
    for (_, label) in RULED {
        let _ = write!(text, " {label} → rule book |");
    }
    let _ = writeln!(text, " DDQN-HVAC kWh | BDQ − DDQN-HVAC |");
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|");
    for (city, period) in cases(rows) {
        let last_ddqn: Vec<f64> = seeds
            .iter()
            .filter(|r| r.city == city && r.period == period && super::seeds::is_main_run(&r.run, &city, "ddqn-hvac"))
            .map(|r| r.energy_kwh)
            .collect();
        let shipped_ddqn = main
            .iter()
            .find(|c| c.name == format!("main-{city}-{period}"))
            .and_then(|c| c.get("ddqn-hvac"))
            .map(|run| run.summary.energy_kwh);
        for source in ["shipped", "last"] {
            let ddqn_mean = match source {
                "shipped" => shipped_ddqn,
                _ => (!last_ddqn.is_empty()).then(|| mean(&last_ddqn)),
            };
            let own = of(rows, &city, &period, source, "none");
            if own.is_empty() {
                continue;
            }
            let label = format!("{} {}", capitalised(&city), capitalised(&period));
            let agents = if source == "shipped" { "shipped".to_owned() } else { format!("last, {} seeds", own.len()) };
            let own_kwh = mean(&own.iter().map(|r| r.energy_kwh).collect::<Vec<_>>());
            let own_heating = mean(&own.iter().map(|r| r.heating_kwh).collect::<Vec<_>>());
            let _ = write!(text, "| {label} | {agents} | {own_kwh:.1} ({own_heating:.1}) |");
            for (ruled, _) in RULED {
                let changes = paired_changes(&own, &of(rows, &city, &period, source, ruled));
                let _ = write!(text, " {} |", change_text(&changes));
            }
            let gap = ddqn_mean.map_or("–".to_owned(), |d| format!("{:+.1}", own_kwh - d));
            let _ = writeln!(text, " {} | {gap} |", ddqn_mean.map_or("–".to_owned(), |d| format!("{d:.1}")));
        }
    }
}

/// The (city, period) cases of `rows`, January first.
fn cases(rows: &[BranchRow]) -> Vec<(String, String)> {
    let mut cases: Vec<(String, String)> = rows.iter().map(|r| (r.city.clone(), r.period.clone())).collect();
    cases.sort_by_key(|(city, period)| (city.clone(), period != "january"));
    cases.dedup();
    cases
}

fn of<'a>(rows: &'a [BranchRow], city: &str, period: &str, source: &str, ruled: &str) -> Vec<&'a BranchRow> {
    let mut found: Vec<&BranchRow> = rows
        .iter()
        .filter(|r| r.city == city && r.period == period && r.source == source && r.ruled == ruled)
        .collect();
    found.sort_by(|a, b| a.run.cmp(&b.run));
    found
}

/// Each agent's change in energy, paired by run; an agent measured only
/// one way is left out.
fn paired_changes(own: &[&BranchRow], ruled: &[&BranchRow]) -> Vec<f64> {
    own.iter().filter_map(|o| ruled.iter().find(|r| r.run == o.run).map(|r| r.energy_kwh - o.energy_kwh)).collect()
}

/// "+1.4" for one agent, "+1.4 [+0.2, +2.5]" (95 % over seeds) for several.
fn change_text(changes: &[f64]) -> String {
    match changes {
        [] => "–".to_owned(),
        [one] => format!("{one:+.1}"),
        several => {
            let interval = stratified_bootstrap(&[several], |s| mean(&s[0]), BOOTSTRAP_REPS, BOOTSTRAP_SEED);
            format!("{:+.1} [{:+.1}, {:+.1}]", interval.point, interval.low, interval.high)
        }
    }
}

/// The budgets the rule reads, and how many runs each needs.
pub const BUDGET_EVERY: u64 = 20;
pub const BUDGET_MAX: u64 = 240;
pub const BUDGET_RUNS: usize = 16;
const BUDGET_CASES: [(&str, &str); 4] =
    [("chicago", "january"), ("merced", "january"), ("chicago", "july"), ("merced", "july")];

/// BDQ against DDQN-HVAC at one budget: each case, the Januarys' and the
/// Julys' means and the four cases' mean, each with its interval, and
/// each agent's mean PMV violation per case.
#[derive(Debug, Clone, PartialEq)]
pub struct BudgetPoint {
    pub episodes: u64,
    /// In `BUDGET_CASES`' order.
    pub cases: Vec<Interval>,
    pub january: Interval,
    pub july: Interval,
    pub overall: Interval,
    /// (BDQ, DDQN-HVAC) mean PMV violation per case.
    pub pmv: Vec<(f64, f64)>,
    /// (BDQ, DDQN-HVAC) mean heating energy per case.
    pub heating: Vec<(f64, f64)>,
}

/// The curve: one point per budget at which every run was measured in
/// both months.
pub fn budget_curve(rows: &[BudgetRow]) -> Vec<BudgetPoint> {
    let mut by_budget: BTreeMap<u64, Vec<&BudgetRow>> = BTreeMap::new();
    for row in rows {
        by_budget.entry(row.episodes).or_default().push(row);
    }
    let mut points = Vec::new();
    for (episodes, rows) in by_budget {
        if episodes % BUDGET_EVERY != 0 {
            continue;
        }
        let strata = |city: &str, period: &str, agent: &str| -> Vec<&BudgetRow> {
            rows.iter().copied().filter(|r| r.city == city && r.period == period && r.agent == agent).collect()
        };
        let complete = BUDGET_CASES.iter().all(|(city, period)| {
            strata(city, period, "bdq").len() * 4 == BUDGET_RUNS
                && strata(city, period, "ddqn-hvac").len() * 4 == BUDGET_RUNS
        });
        if !complete {
            continue;
        }
        let energies = |rows: &[&BudgetRow]| rows.iter().map(|r| r.energy_kwh).collect::<Vec<f64>>();
        let all: Vec<Vec<f64>> = BUDGET_CASES
            .iter()
            .flat_map(|(city, period)| {
                [energies(&strata(city, period, "bdq")), energies(&strata(city, period, "ddqn-hvac"))]
            })
            .collect();
        let over = |first: usize, count: usize| {
            let borrowed: Vec<&[f64]> = all[2 * first..2 * (first + count)].iter().map(Vec::as_slice).collect();
            stratified_bootstrap(&borrowed, mean_saving_over_cases, BOOTSTRAP_REPS, BOOTSTRAP_SEED)
        };
        let averaged = |rows: &[&BudgetRow], value: fn(&BudgetRow) -> f64| {
            mean(&rows.iter().map(|r| value(r)).collect::<Vec<_>>())
        };
        let per_case = |value: fn(&BudgetRow) -> f64| -> Vec<(f64, f64)> {
            BUDGET_CASES
                .iter()
                .map(|(city, period)| {
                    (averaged(&strata(city, period, "bdq"), value), averaged(&strata(city, period, "ddqn-hvac"), value))
                })
                .collect()
        };
        points.push(BudgetPoint {
            episodes,
            cases: (0..4).map(|case| over(case, 1)).collect(),
            january: over(0, 2),
            july: over(2, 2),
            overall: over(0, 4),
            pmv: per_case(|r| r.pmv_violation),
            heating: per_case(|r| r.heating_kwh),
        });
    }
    points
}

/// The table at the budgets the issue names (80, 160, 240), each row
/// there only once measured, with the paper's one run beside them.
pub fn budget_table(text: &mut String, points: &[BudgetPoint]) {
    let mut shown = vec![80, 160, BUDGET_MAX];
    // The furthest budget measured so far, while the runs go on.
    if let Some(last) = points.last().filter(|p| !shown.contains(&p.episodes)) {
        shown.push(last.episodes);
        shown.sort_unstable();
    }
    let _ = writeln!(
        text,
        "| episodes | Chicago January | Merced January | **January mean** | Chicago July | Merced July | July mean | \
         four-case mean | PMV viol. BDQ / DDQN-HVAC, Januarys |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|");
    for budget in shown {
        match points.iter().find(|p| p.episodes == budget) {
            Some(p) => {
                let _ = writeln!(
                    text,
                    "| {budget} | {} | {} | **{}** | {} | {} | {} | {} | {:.1} / {:.1} %, {:.1} / {:.1} % |",
                    p.cases[0].percent(),
                    p.cases[1].percent(),
                    p.january.percent(),
                    p.cases[2].percent(),
                    p.cases[3].percent(),
                    p.july.percent(),
                    p.overall.percent(),
                    100.0 * p.pmv[0].0,
                    100.0 * p.pmv[0].1,
                    100.0 * p.pmv[1].0,
                    100.0 * p.pmv[1].1
                );
            }
            None => {
                let _ = writeln!(text, "| {budget} | *not measured yet* | | | | | | | |");
            }
        }
    }
    let [(_, _, january), (_, _, july), (_, _, average)] = paper::SAVINGS;
    let _ = writeln!(
        text,
        "| *paper (one run, Chicago)* | *{:+.1} %* | – | – | *{:+.1} %* | – | – | *{:+.1} %* | – |",
        100.0 * january,
        100.0 * july,
        100.0 * average
    );
}

/// The committed rule applied to the curve, in a sentence.
pub fn budget_verdict(points: &[BudgetPoint]) -> String {
    let Some(last) = points.last() else {
        return "No budget has all sixteen runs measured yet, so the rule has nothing to read.".to_owned();
    };
    let measured: Vec<String> = points.iter().map(|p| p.episodes.to_string()).collect();
    let closes = first_from_which(points, |p| p.january.high >= 0.0);
    let wins = first_from_which(points, |p| p.january.low > 0.0);
    let mut text = format!(
        "Measured at {} episodes ({} of the {} budgets the rule names). ",
        measured.join(", "),
        points.len(),
        BUDGET_MAX / BUDGET_EVERY
    );
    match closes {
        Some(b) => {
            let _ = write!(text, "By the committed rule the January gap closes at {b} episodes");
        }
        None => {
            let _ =
                write!(text, "By the committed rule the January gap does not close up to {} episodes", last.episodes);
        }
    }
    let _ = write!(text, ": the two Januarys' mean saving is {} at {} episodes", last.january.percent(), last.episodes);
    if let Some(b) = wins {
        let _ = write!(text, ", and BDQ wins January from {b} episodes on");
    }
    text.push('.');
    if last.episodes < BUDGET_MAX {
        let _ = write!(text, " The budgets above {} are not measured yet, so this can still change.", last.episodes);
    }
    text
}

/// The smallest budget from which `holds` holds at every budget measured.
fn first_from_which(points: &[BudgetPoint], holds: impl Fn(&BudgetPoint) -> bool) -> Option<u64> {
    let tail = points.iter().rev().take_while(|p| holds(p)).count();
    (tail > 0).then(|| points[points.len() - tail].episodes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(city: &str, agent: &str, seed: u64, episodes: u64, period: &str, energy_kwh: f64) -> BudgetRow {
        BudgetRow {
            city: city.into(),
            agent: agent.into(),
            run: format!("{city}-{agent}-seed{seed}"),
            seed,
            episodes,
            period: period.into(),
            energy_kwh,
            hvac_kwh: energy_kwh - 200.0,
            lights_kwh: 200.0,
            pmv_violation: 0.01,
            illuminance_violation: 0.0,
            co2_violation: 0.0,
            heating_kwh: energy_kwh - 250.0,
            cooling_kwh: 0.0,
            fans_kwh: 50.0,
        }
    }

    /// Four seeds per agent and case at `episodes`: DDQN-HVAC at 1000 kWh,
    /// BDQ at `january` and `july` kWh (plus a seed's spread of 0..3 kWh).
    fn budget(episodes: u64, january: f64, july: f64) -> Vec<BudgetRow> {
        let mut rows = Vec::new();
        for (city, period) in BUDGET_CASES {
            for seed in 0..4 {
                let bdq = if period == "january" { january } else { july };
                rows.push(row(city, "bdq", seed, episodes, period, bdq + seed as f64));
                rows.push(row(city, "ddqn-hvac", seed, episodes, period, 1000.0 + seed as f64));
            }
        }
        rows
    }

    #[test]
    fn a_budget_counts_only_with_all_sixteen_runs_in_both_months() {
        let mut rows = budget(20, 1050.0, 850.0);
        rows.extend(budget(40, 1000.0, 850.0));
        rows.pop(); // one run's July missing at 40
        let points = budget_curve(&rows);
        assert_eq!(points.iter().map(|p| p.episodes).collect::<Vec<_>>(), [20]);
        // January: 1 − 1051.5/1001.5 in both cities.
        assert!((points[0].january.point - (1.0 - 1051.5 / 1001.5)).abs() < 1e-12, "{:?}", points[0].january);
        assert!((points[0].july.point - (1.0 - 851.5 / 1001.5)).abs() < 1e-12);
        assert!((points[0].overall.point - (points[0].january.point + points[0].july.point) / 2.0).abs() < 1e-12);
        assert!(points[0].january.low <= points[0].january.point && points[0].january.point <= points[0].january.high);
    }

    #[test]
    fn the_rule_names_the_budget_from_which_the_gap_stays_closed() {
        let table = [
            // (January kWh at 20, 40, 60, 80) → where the gap closes, where BDQ wins.
            ([1100.0, 1100.0, 1100.0, 1100.0], None, None),
            ([1100.0, 1000.0, 1100.0, 1000.0], Some(80), None),
            ([1100.0, 1000.0, 950.0, 900.0], Some(40), Some(60)),
            ([900.0, 1100.0, 900.0, 900.0], Some(60), Some(60)),
        ];
        for (januarys, closes, wins) in table {
            let rows: Vec<BudgetRow> =
                januarys.iter().zip([20, 40, 60, 80]).flat_map(|(&jan, at)| budget(at, jan, 800.0)).collect();
            let points = budget_curve(&rows);
            assert_eq!(first_from_which(&points, |p| p.january.high >= 0.0), closes, "{januarys:?}");
            assert_eq!(first_from_which(&points, |p| p.january.low > 0.0), wins, "{januarys:?}");
            let verdict = budget_verdict(&points);
            match closes {
                Some(b) => assert!(verdict.contains(&format!("closes at {b} episodes")), "{verdict}"),
                None => assert!(verdict.contains("does not close up to 80 episodes"), "{verdict}"),
            }
            assert!(verdict.contains("not measured yet"), "80 of 240: {verdict}");
        }
    }

    #[test]
    fn the_budget_table_shows_the_named_budgets_and_says_which_are_missing() {
        let points = budget_curve(&budget(80, 1100.0, 800.0));
        let table = super::super::tables::block(|t| budget_table(t, &points));
        let lines: Vec<&str> = table.lines().collect();
        assert!(lines[2].starts_with("| 80 | -10.0 % [-10.1, -9.8] |"), "{}", lines[2]);
        assert_eq!(lines[3], "| 160 | *not measured yet* | | | | | | | |");
        // While the runs go on, the furthest budget measured is shown too.
        let mut rows = budget(80, 1100.0, 800.0);
        rows.extend(budget(100, 1000.0, 800.0));
        let table = super::super::tables::block(|t| budget_table(t, &budget_curve(&rows)));
        let budgets: Vec<&str> = table.lines().skip(2).map(|l| l.split(" | ").next().unwrap()).collect();
        assert_eq!(budgets, ["| 80", "| 100", "| 160", "| 240", "| *paper (one run, Chicago)*"]);
        assert!(lines[5].starts_with("| *paper (one run, Chicago)* | *+3.9 %* |"), "{}", lines[5]);
    }

    fn summary(heating: Option<f64>, cooling: f64, fans: f64, lights: f64) -> super::super::ControllerRun {
        let comfort = serde_json::json!({ "mean": 0.0, "std": 0.0, "violation_rate": 0.0 });
        let mut json = serde_json::json!({
            "weather": "Chicago", "period": "January 2017", "controller": "c",
            "energy_kwh": heating.unwrap_or(0.0) + cooling + fans + lights,
            "hvac_kwh": heating.unwrap_or(0.0) + cooling + fans, "lights_kwh": lights,
            "pmv": comfort, "illuminance": comfort, "co2": comfort,
        });
        if let Some(heating) = heating {
            json["heating_kwh"] = heating.into();
            json["cooling_kwh"] = cooling.into();
            json["fans_kwh"] = fans.into();
        }
        super::super::ControllerRun {
            name: String::new(),
            summary: serde_json::from_value(json).unwrap(),
            daily_kwh: Vec::new(),
        }
    }

    #[test]
    fn the_breakdown_sets_each_part_beside_ddqn_hvacs_and_dashes_what_was_not_measured() {
        let named =
            |name: &str, run: super::super::ControllerRun| super::super::ControllerRun { name: name.into(), ..run };
        let comparison = |name: &str, rule_based_heating| Comparison {
            name: name.into(),
            controllers: vec![
                named("rule-based", summary(rule_based_heating, 0.0, 90.0, 220.0)),
                named("ddqn-hvac", summary(Some(1300.0), 2.0, 70.0, 220.0)),
                named("bdq", summary(Some(1350.4), 2.9, 72.9, 219.2)),
            ],
        };
        let table = super::super::tables::block(|t| {
            breakdown_table(
                t,
                &[comparison("main-chicago-january", Some(1800.0)), comparison("main-merced-january", None)],
            )
        });
        let lines: Vec<&str> = table.lines().collect();
        assert_eq!(
            lines[2],
            "| Chicago January | 1800 / 0 / 90 / 220 | – | 1300 / 2 / 70 / 220 | 1350 / 3 / 73 / 219 | +50 / +1 / +3 / -1 |"
        );
        assert_eq!(
            lines[3],
            "| Merced January | – / – / – / 220 | – | 1300 / 2 / 70 / 220 | 1350 / 3 / 73 / 219 | +50 / +1 / +3 / -1 |"
        );
        // Half a kWh either way shows as no difference.
        let mut close = comparison("main-chicago-july", None);
        close.controllers[2] = named("bdq", summary(Some(1300.3), 2.0, 70.0, 219.8));
        let table = super::super::tables::block(|t| breakdown_table(t, &[close]));
        assert!(table.ends_with("| 0 / 0 / 0 / 0 |"), "{table}");
    }

    fn branch(run: &str, source: &str, ruled: &str, energy_kwh: f64) -> BranchRow {
        BranchRow {
            city: "chicago".into(),
            source: source.into(),
            run: run.into(),
            seed: 0,
            episodes: 80,
            period: "january".into(),
            ruled: ruled.into(),
            energy_kwh,
            hvac_kwh: energy_kwh - 220.0,
            lights_kwh: 220.0,
            heating_kwh: energy_kwh - 300.0,
            cooling_kwh: 0.0,
            fans_kwh: 80.0,
            pmv_violation: 0.0,
            illuminance_violation: 0.0,
            co2_violation: 0.0,
        }
    }

    #[test]
    fn the_branch_table_pairs_each_agent_with_itself() {
        let mut rows =
            vec![branch("shipped", "shipped", "none", 1645.0), branch("shipped", "shipped", "window", 1600.0)];
        for (run, own, lighting) in [("a", 1650.0, 1652.0), ("b", 1660.0, 1664.0)] {
            rows.push(branch(run, "last", "none", own));
            rows.push(branch(run, "last", "lighting", lighting));
        }
        let ddqn = SeedRow {
            city: "chicago".into(),
            agent: "ddqn-hvac".into(),
            run: "chicago-ddqn-hvac".into(),
            seed: 0,
            episodes: 80,
            period: "january".into(),
            energy_kwh: 1600.0,
            hvac_kwh: 1380.0,
            lights_kwh: 220.0,
            pmv_violation: 0.0,
            illuminance_violation: 0.0,
            co2_violation: 0.0,
        };
        let main = Comparison {
            name: "main-chicago-january".into(),
            controllers: vec![super::super::ControllerRun {
                name: "ddqn-hvac".into(),
                ..summary(Some(1300.0), 2.0, 70.0, 222.0)
            }],
        };
        let table = super::super::tables::block(|t| branch_table(t, &rows, &[ddqn], &[main]));
        let lines: Vec<&str> = table.lines().collect();
        // The shipped BDQ beside the shipped DDQN-HVAC (1594 kWh), the last agents beside the last ones.
        assert_eq!(lines[2], "| Chicago January | shipped | 1645.0 (1345.0) | – | – | -45.0 | – | 1594.0 | +51.0 |");
        // Mean of +2 and +4, paired by run, not the difference of means of unpaired rows.
        assert!(
            lines[3].starts_with("| Chicago January | last, 2 seeds | 1655.0 (1355.0) | +3.0 [+2.0, +4.0] | – |"),
            "{}",
            lines[3]
        );
        assert!(lines[3].ends_with("| 1600.0 | +55.0 |"), "{}", lines[3]);
    }
}
