//! The main table over seeds: every seed's last agent of the main runs
//! (`seeds.csv`, written by `scripts/experiments.sh seeds`) beside the
//! baselines' runs of the same cases, summarised with the estimators of
//! [`crate::stats`]. The last agents need no choice among snapshots, so
//! their spread over seeds is what an interval can be drawn from; the
//! pre-registered choice is one agent per case and stands beside them.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{invalid, Error, Result};
use serde::Deserialize;

use super::{paper, Comparison, RunSummary, TARGET_OTHER_VIOLATION, TARGET_PMV_POINTS, TARGET_VS_DDQN};
use crate::stats::{
    interquartile_saving, mean, mean_saving_over_cases, probability_of_improvement, stratified_bootstrap, Interval,
    BOOTSTRAP_REPS, BOOTSTRAP_SEED,
};

/// One row of `seeds.csv`: one seed's last agent, greedy on one case.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SeedRow {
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
}

pub fn read_seeds(path: &Path) -> Result<Vec<SeedRow>> {
    csv::Reader::from_path(path)
        .and_then(|mut reader| reader.deserialize().collect::<Result<Vec<SeedRow>, _>>())
        .map_err(Error::table(path))
}

/// Whether `run` is one of the main table's runs of `city` and `agent`:
/// `CITY-AGENT` for seed 0, `CITY-AGENT-seedN` for the others (other runs
/// in `seeds.csv` are variants and earlier settings).
pub fn is_main_run(run: &str, city: &str, agent: &str) -> bool {
    let Some(rest) = run.strip_prefix(city).and_then(|r| r.strip_prefix('-')).and_then(|r| r.strip_prefix(agent))
    else {
        return false;
    };
    rest.is_empty()
        || rest.strip_prefix("-seed").is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// The agents of the main table, as `seeds.csv` names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agent {
    Bdq,
    DdqnHvac,
}

impl Agent {
    pub fn name(self) -> &'static str {
        match self {
            Agent::Bdq => "bdq",
            Agent::DdqnHvac => "ddqn-hvac",
        }
    }
}

/// What BDQ's energy is set against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    RuleBased,
    Setback,
    DdqnHvac,
}

/// One case of the main table (a city's month on the TMY3): both agents'
/// seeds and the baselines' runs.
#[derive(Debug, Clone)]
pub struct CaseSeeds {
    /// "Chicago January".
    pub label: String,
    pub rule_based: RunSummary,
    pub setback: RunSummary,
    pub bdq: Vec<SeedRow>,
    pub ddqn: Vec<SeedRow>,
}

impl CaseSeeds {
    pub fn pmv_limit(&self) -> f64 {
        self.rule_based.pmv.violation_rate + TARGET_PMV_POINTS
    }

    /// Within every comfort limit of the target.
    pub fn keeps_limits(&self, row: &SeedRow) -> bool {
        row.pmv_violation <= self.pmv_limit()
            && row.illuminance_violation <= TARGET_OTHER_VIOLATION
            && row.co2_violation <= TARGET_OTHER_VIOLATION
    }

    fn seeds(&self, agent: Agent) -> &[SeedRow] {
        match agent {
            Agent::Bdq => &self.bdq,
            Agent::DdqnHvac => &self.ddqn,
        }
    }

    /// The case's two strata for a saving of BDQ against `baseline`: BDQ's
    /// seeds' energies, then the baseline's (one value for a baseline
    /// without seeds).
    fn strata(&self, baseline: Baseline, keep: impl Fn(&SeedRow) -> bool) -> [Vec<f64>; 2] {
        let energies = |rows: &[SeedRow]| rows.iter().filter(|r| keep(r)).map(|r| r.energy_kwh).collect::<Vec<_>>();
        let against = match baseline {
            Baseline::RuleBased => vec![self.rule_based.energy_kwh],
            Baseline::Setback => vec![self.setback.energy_kwh],
            Baseline::DdqnHvac => energies(&self.ddqn),
        };
        [energies(&self.bdq), against]
    }
}

/// The main table's cases with their seeds: for each main comparison
/// (`main-CITY-PERIOD`), the last agents of both agents' main runs.
pub fn cases(seeds: &[SeedRow], main: &[Comparison]) -> Result<Vec<CaseSeeds>> {
    let mut cases = Vec::new();
    for comparison in main {
        let Some((city, period)) = comparison.name.strip_prefix("main-").and_then(|rest| rest.split_once('-')) else {
            invalid!("{}: a main comparison is named main-CITY-PERIOD", comparison.name);
        };
        let rows = |agent: Agent| -> Vec<SeedRow> {
            let mut rows: Vec<SeedRow> = seeds
                .iter()
                .filter(|r| r.period == period && r.city == city && is_main_run(&r.run, city, agent.name()))
                .cloned()
                .collect();
            rows.sort_by_key(|r| r.seed);
            rows
        };
        let baseline = |name: &str| {
            comparison
                .get(name)
                .map(|run| run.summary.clone())
                .ok_or_else(|| Error::Invalid(format!("{}: no {name} run", comparison.name)))
        };
        let (bdq, ddqn) = (rows(Agent::Bdq), rows(Agent::DdqnHvac));
        if bdq.is_empty() || ddqn.is_empty() {
            invalid!(
                "seeds.csv has no last agents of {city}'s main runs in {period} (runs {city}-bdq*, {city}-ddqn-hvac*)"
            );
        }
        cases.push(CaseSeeds {
            label: comparison.label(),
            rule_based: baseline("rule-based")?,
            setback: baseline("setback")?,
            bdq,
            ddqn,
        });
    }
    Ok(cases)
}

pub(super) fn capitalised(word: &str) -> String {
    let mut chars = word.chars();
    chars.next().map(|first| first.to_uppercase().chain(chars).collect()).unwrap_or_default()
}

/// BDQ's saving against `baseline` over `cases` (the mean over cases of
/// 1 − mean BDQ / mean baseline), with its interval; None where a case has
/// no seed that `keep` keeps.
pub fn saving(cases: &[&CaseSeeds], baseline: Baseline, keep: impl Fn(&SeedRow) -> bool + Copy) -> Option<Interval> {
    let strata: Vec<Vec<f64>> = cases.iter().flat_map(|case| case.strata(baseline, keep)).collect();
    if strata.iter().any(Vec::is_empty) {
        return None;
    }
    let borrowed: Vec<&[f64]> = strata.iter().map(Vec::as_slice).collect();
    Some(stratified_bootstrap(&borrowed, mean_saving_over_cases, BOOTSTRAP_REPS, BOOTSTRAP_SEED))
}

/// The interquartile mean over every (case, seed) of BDQ's saving against
/// `baseline`'s mean in that case, with its interval.
pub fn interquartile(cases: &[&CaseSeeds], baseline: Baseline) -> Interval {
    let strata: Vec<Vec<f64>> = cases.iter().flat_map(|case| case.strata(baseline, |_| true)).collect();
    let borrowed: Vec<&[f64]> = strata.iter().map(Vec::as_slice).collect();
    stratified_bootstrap(&borrowed, interquartile_saving, BOOTSTRAP_REPS, BOOTSTRAP_SEED)
}

/// P(a BDQ seed uses less energy than a DDQN-HVAC seed), averaged over
/// `cases`, with its interval.
pub fn improvement(cases: &[&CaseSeeds]) -> Interval {
    let strata: Vec<Vec<f64>> = cases.iter().flat_map(|case| case.strata(Baseline::DdqnHvac, |_| true)).collect();
    let borrowed: Vec<&[f64]> = strata.iter().map(Vec::as_slice).collect();
    stratified_bootstrap(&borrowed, probability_of_improvement, BOOTSTRAP_REPS, BOOTSTRAP_SEED)
}

fn mean_of(rows: &[SeedRow], value: impl Fn(&SeedRow) -> f64) -> f64 {
    mean(&rows.iter().map(value).collect::<Vec<_>>())
}

fn signed(x: Option<f64>) -> String {
    x.map(|x| format!("{:+.1} %", 100.0 * x)).unwrap_or_else(|| "–".into())
}

/// The main table over seeds: the last agents with their intervals beside
/// the pre-registered choice (the `main` comparisons' agents).
pub fn main_table(text: &mut String, cases: &[CaseSeeds], main: &[Comparison]) {
    let _ = writeln!(
        text,
        "| case | seeds | rule-based kWh | setback kWh | DDQN-HVAC kWh | BDQ kWh | BDQ vs rule-based | vs setback | \
         vs DDQN-HVAC | P(BDQ < DDQN-HVAC) | chosen: vs rule-based | vs setback | vs DDQN-HVAC |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let chosen = |case: &CaseSeeds, baseline: &str| {
        main.iter().find(|c| c.label() == case.label).and_then(|c| c.saved("bdq", baseline))
    };
    let all = |_: &SeedRow| true;
    for case in cases {
        let one = [case];
        let _ = writeln!(
            text,
            "| {} | {}, {} | {:.0} | {:.0} | {:.0} | {:.0} | {} | {} | {} | {} | {} | {} | {} |",
            case.label,
            case.bdq.len(),
            case.ddqn.len(),
            case.rule_based.energy_kwh,
            case.setback.energy_kwh,
            mean_of(&case.ddqn, |r| r.energy_kwh),
            mean_of(&case.bdq, |r| r.energy_kwh),
            percent_interval(saving(&one, Baseline::RuleBased, all)),
            percent_interval(saving(&one, Baseline::Setback, all)),
            percent_interval(saving(&one, Baseline::DdqnHvac, all)),
            improvement(&one).plain(),
            signed(chosen(case, "rule-based")),
            signed(chosen(case, "setback")),
            signed(chosen(case, "ddqn-hvac")),
        );
    }
    let every: Vec<&CaseSeeds> = cases.iter().collect();
    let chosen_mean = |baseline: &str| -> Option<f64> {
        let savings: Option<Vec<f64>> = cases.iter().map(|case| chosen(case, baseline)).collect();
        savings.filter(|s| !s.is_empty()).map(|s| mean(&s))
    };
    let _ = writeln!(
        text,
        "| **mean** | | | | | | **{}** | **{}** | **{}** | **{}** | **{}** | **{}** | **{}** |",
        percent_interval(saving(&every, Baseline::RuleBased, all)),
        percent_interval(saving(&every, Baseline::Setback, all)),
        percent_interval(saving(&every, Baseline::DdqnHvac, all)),
        improvement(&every).plain(),
        signed(chosen_mean("rule-based")),
        signed(chosen_mean("setback")),
        signed(chosen_mean("ddqn-hvac")),
    );
    let _ = writeln!(
        text,
        "| IQM | | | | | | {} | {} | {} | | | | |",
        interquartile(&every, Baseline::RuleBased).percent(),
        interquartile(&every, Baseline::Setback).percent(),
        interquartile(&every, Baseline::DdqnHvac).percent(),
    );
    let (_, paper_vs_rule, paper_vs_ddqn) = paper::SAVINGS[2];
    let _ = writeln!(
        text,
        "| *paper (one run)* | | | | | | *{}* | – | *{}* | – | | | |\n",
        signed(Some(paper_vs_rule)),
        signed(Some(paper_vs_ddqn)),
    );
}

/// BDQ's last agents' mean saving against `baseline` over every case, as
/// "+5.2 % [+1.1, +9.0]".
pub fn mean_saving_text(cases: &[CaseSeeds], baseline: Baseline) -> String {
    percent_interval(saving(&cases.iter().collect::<Vec<_>>(), baseline, |_| true))
}

fn percent_interval(interval: Option<Interval>) -> String {
    interval.map(|i| i.percent()).unwrap_or_else(|| "–".into())
}

/// Comfort by seed: how many seeds of each agent keep every limit, their
/// mean violations, and the energy comparison over those seeds only.
pub fn comfort_table(text: &mut String, cases: &[CaseSeeds]) {
    let _ = writeln!(
        text,
        "| case | PMV limit | BDQ seeds within every limit | DDQN-HVAC seeds within | BDQ PMV / lux / CO2 viol. | \
         DDQN-HVAC PMV / lux / CO2 viol. | BDQ vs DDQN-HVAC, seeds within only |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|");
    for case in cases {
        let within = |agent: Agent| case.seeds(agent).iter().filter(|r| case.keeps_limits(r)).count();
        let violations = |agent: Agent| {
            let rows = case.seeds(agent);
            format!(
                "{:.1} / {:.1} / {:.1} %",
                100.0 * mean_of(rows, |r| r.pmv_violation),
                100.0 * mean_of(rows, |r| r.illuminance_violation),
                100.0 * mean_of(rows, |r| r.co2_violation)
            )
        };
        let _ = writeln!(
            text,
            "| {} | {:.1} % | {} of {} | {} of {} | {} | {} | {} |",
            case.label,
            100.0 * case.pmv_limit(),
            within(Agent::Bdq),
            case.bdq.len(),
            within(Agent::DdqnHvac),
            case.ddqn.len(),
            violations(Agent::Bdq),
            violations(Agent::DdqnHvac),
            percent_interval(saving(&[case], Baseline::DdqnHvac, |r| case.keeps_limits(r))),
        );
    }
    let _ = writeln!(text);
}

/// Whether the last agents meet the target: their mean saving against
/// DDQN-HVAC at least the target with the interval's lower bound above 0,
/// and in every case the seeds' mean PMV violation within rule-based's + 3
/// points and their mean illuminance and CO2 violation within 2 %.
pub fn target(cases: &[CaseSeeds]) -> String {
    let every: Vec<&CaseSeeds> = cases.iter().collect();
    let Some(vs_ddqn) = saving(&every, Baseline::DdqnHvac, |_| true) else {
        return "no seeds".into();
    };
    let comfort_missed: Vec<String> = cases
        .iter()
        .filter(|case| {
            mean_of(&case.bdq, |r| r.pmv_violation) > case.pmv_limit()
                || mean_of(&case.bdq, |r| r.illuminance_violation) > TARGET_OTHER_VIOLATION
                || mean_of(&case.bdq, |r| r.co2_violation) > TARGET_OTHER_VIOLATION
        })
        .map(|case| case.label.clone())
        .collect();
    let energy = if vs_ddqn.point >= TARGET_VS_DDQN && vs_ddqn.low > 0.0 {
        "met".to_owned()
    } else {
        format!(
            "**missed** ({:+.1} % against the {:.0} % asked{})",
            100.0 * vs_ddqn.point,
            100.0 * TARGET_VS_DDQN,
            if vs_ddqn.low > 0.0 { ", lower bound above 0" } else { ", lower bound not above 0" }
        )
    };
    let comfort = if comfort_missed.is_empty() {
        "kept in every case".to_owned()
    } else {
        format!("**missed** in {}", comfort_missed.join(", "))
    };
    format!("energy {energy}; comfort {comfort}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn main_runs_are_the_city_agent_runs_and_their_seeds() {
        for (run, expected) in [
            ("chicago-bdq", true),
            ("chicago-bdq-seed7", true),
            ("chicago-bdq-seed12", true),
            ("chicago-ddqn-hvac", false),
            ("chicago-bdq-seed", false),
            ("chicago-bdq-seedx", false),
            ("chicago-bdq-ensemble", false),
            ("retrained-chicago-bdq", false),
            ("before-heating-setback-chicago-bdq-seed1", false),
            ("merced-bdq", false),
        ] {
            assert_eq!(is_main_run(run, "chicago", "bdq"), expected, "{run}");
        }
        assert!(is_main_run("merced-ddqn-hvac-seed3", "merced", "ddqn-hvac"));
    }

    fn row(agent: &str, seed: u64, energy_kwh: f64, pmv_violation: f64) -> SeedRow {
        SeedRow {
            city: "chicago".into(),
            agent: agent.into(),
            run: if seed == 0 { format!("chicago-{agent}") } else { format!("chicago-{agent}-seed{seed}") },
            seed,
            episodes: 80,
            period: "january".into(),
            energy_kwh,
            hvac_kwh: energy_kwh - 200.0,
            lights_kwh: 200.0,
            pmv_violation,
            illuminance_violation: 0.0,
            co2_violation: 0.0,
        }
    }

    fn summary(energy_kwh: f64, pmv_violation: f64) -> RunSummary {
        serde_json::from_value(serde_json::json!({
            "weather": "Chicago O'Hare TMY3", "period": "January 2017", "controller": "x",
            "energy_kwh": energy_kwh, "hvac_kwh": energy_kwh, "lights_kwh": 0.0,
            "pmv": {"mean": 0.0, "std": 0.0, "violation_rate": pmv_violation},
            "illuminance": {"mean": 0.0, "std": 0.0, "violation_rate": 0.0},
            "co2": {"mean": 0.0, "std": 0.0, "violation_rate": 0.0},
        }))
        .unwrap()
    }

    fn case() -> CaseSeeds {
        CaseSeeds {
            label: "Chicago January".into(),
            rule_based: summary(2000.0, 0.04),
            setback: summary(1800.0, 0.06),
            bdq: vec![row("bdq", 0, 1500.0, 0.01), row("bdq", 1, 1700.0, 0.09)],
            ddqn: vec![row("ddqn-hvac", 0, 1600.0, 0.02), row("ddqn-hvac", 1, 1600.0, 0.03)],
        }
    }

    #[test]
    fn savings_are_of_the_seeds_mean_against_each_baseline() {
        let case = case();
        let all = |_: &SeedRow| true;
        for (baseline, expected) in [
            (Baseline::RuleBased, 1.0 - 1600.0 / 2000.0),
            (Baseline::Setback, 1.0 - 1600.0 / 1800.0),
            (Baseline::DdqnHvac, 0.0),
        ] {
            let interval = saving(&[&case], baseline, all).unwrap();
            assert!((interval.point - expected).abs() < 1e-12, "{baseline:?}: {interval:?}");
            assert!(interval.low <= interval.point && interval.point <= interval.high);
        }
    }

    #[test]
    fn the_comparison_within_limits_keeps_only_the_seeds_that_keep_them() {
        let case = case();
        // BDQ seed 1 has 9 % PMV violation against a limit of 7 %.
        let within = saving(&[&case], Baseline::DdqnHvac, |r| case.keeps_limits(r)).unwrap();
        assert!((within.point - (1.0 - 1500.0 / 1600.0)).abs() < 1e-12, "{within:?}");
        let mut nobody = case.clone();
        nobody.rule_based = summary(2000.0, 0.0);
        let limits = nobody.clone();
        assert!(saving(&[&nobody], Baseline::DdqnHvac, |r| limits.keeps_limits(r) && r.energy_kwh > 1e9).is_none());
    }

    #[test]
    fn the_target_names_a_miss_on_energy_and_on_comfort() {
        let mut case = case();
        assert!(
            target(std::slice::from_ref(&case)).starts_with("energy **missed** (+0.0 %"),
            "{}",
            target(&[case.clone()])
        );
        // The BDQ seeds' mean PMV violation, 5 %, is within 4 + 3 points.
        assert!(target(std::slice::from_ref(&case)).ends_with("comfort kept in every case"));
        for row in &mut case.bdq {
            row.energy_kwh -= 400.0;
            row.pmv_violation = 0.08;
        }
        assert_eq!(target(&[case]), "energy met; comfort **missed** in Chicago January");
    }

    #[test]
    fn a_mean_saving_above_the_target_with_a_lower_bound_at_or_below_zero_misses_it() {
        // BDQ's seeds average 10 % below DDQN-HVAC's, but one of them is
        // 20 % above: the interval reaches below 0.
        let mut case = case();
        case.bdq = vec![
            row("bdq", 0, 1100.0, 0.01),
            row("bdq", 1, 1100.0, 0.01),
            row("bdq", 2, 1100.0, 0.01),
            row("bdq", 3, 1920.0, 0.01),
        ];
        let interval = saving(&[&case], Baseline::DdqnHvac, |_| true).unwrap();
        assert!(interval.point >= TARGET_VS_DDQN && interval.low <= 0.0, "{interval:?}");
        let verdict = target(&[case]);
        assert!(verdict.starts_with("energy **missed** (+"), "{verdict}");
        assert!(verdict.contains(", lower bound not above 0)"), "{verdict}");
    }

    #[test]
    fn improvement_is_the_share_of_seed_pairs_where_bdq_uses_less() {
        let case = case();
        // 1500 beats both 1600s, 1700 neither.
        assert_eq!(improvement(&[&case]).point, 0.5);
    }
}
