//! The README's generated Markdown tables of the chosen agents, the sweeps,
//! the selection and the training runs. Headings and prose are the
//! template's.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::{
    paper, Candidate, Comparison, RunSummary, TrainingRun, TARGET_OTHER_VIOLATION, TARGET_PMV_POINTS, TARGET_VS_DDQN,
    TARGET_VS_RULE_BASED,
};

/// A block written by `write`, without the blank line a table ends with.
pub fn block(write: impl FnOnce(&mut String)) -> String {
    let mut text = String::new();
    write(&mut text);
    text.trim_end().to_owned()
}

pub fn percent(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

pub fn signed_percent(x: Option<f64>) -> String {
    x.map(|x| format!("{:+.1} %", 100.0 * x)).unwrap_or_else(|| "–".into())
}

/// The paper's Chicago rule-based row for a period label ("January 2017").
fn paper_rule_based(case: &RunSummary) -> Option<(f64, f64, f64, f64, f64)> {
    if !case.weather.contains("Chicago") {
        return None;
    }
    paper::RULE_BASED_CHICAGO
        .iter()
        .find(|(month, ..)| case.period.starts_with(month))
        .map(|&(_, pmv, violation, lux, co2, kwh)| (pmv, violation, lux, co2, kwh))
}

/// Each controller's comfort and energy per case, with the paper's
/// rule-based row under Chicago's cases.
pub fn main_table(text: &mut String, comparisons: &[Comparison]) {
    let _ = writeln!(
        text,
        "| case | controller | PMV | PMV viol. | illuminance | lux viol. | CO2 | CO2 viol. | energy kWh |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|");
    for comparison in comparisons {
        let case = comparison.label();
        for run in &comparison.controllers {
            let s = &run.summary;
            let _ = writeln!(
                text,
                "| {case} | {} | {:+.2} ± {:.2} | {} | {:.0} ± {:.0} | {} | {:.0} ± {:.0} | {} | {:.0} |",
                run.name,
                s.pmv.mean,
                s.pmv.std,
                percent(s.pmv.violation_rate),
                s.illuminance.mean,
                s.illuminance.std,
                percent(s.illuminance.violation_rate),
                s.co2.mean,
                s.co2.std,
                percent(s.co2.violation_rate),
                s.energy_kwh
            );
        }
        if let Some((pmv, violation, lux, co2, kwh)) = paper_rule_based(&comparison.controllers[0].summary) {
            let _ = writeln!(
                text,
                "| {case} | *paper's rule-based* | {pmv:+.2} | {} | {lux:.0} | – | {co2:.0} | – | {kwh:.0} |",
                percent(violation)
            );
        }
    }
}

/// BOPTEST's core KPIs of each main run whose summary has them (the paper
/// reports none, so no row of it stands beside these).
pub fn kpi_table(text: &mut String, comparisons: &[Comparison]) {
    let _ = writeln!(
        text,
        "| case | controller | tdis K·h | idis ppm·h | ener kWh/m² | cost /m² | emis kg CO2/m² | pele kW/m² | time_rat |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|");
    for comparison in comparisons {
        let case = comparison.label();
        for run in &comparison.controllers {
            let Some(k) = &run.summary.kpis else { continue };
            let _ = writeln!(
                text,
                "| {case} | {} | {:.1} | {:.0} | {:.2} | {:.2} | {:.2} | {:.4} | {:.1e} |",
                run.name, k.tdis_kh, k.idis_ppmh, k.ener_kwh_m2, k.cost_per_m2, k.emis_kg_m2, k.pele_kw_m2, k.time_rat
            );
        }
    }
}

/// Whether a savings table ends with the paper's rows: beside the main
/// table's, not beside held-out weather the paper never ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperRows {
    Beside,
    Without,
}

/// BDQ's savings per case and on average, with the target's verdict.
pub fn savings_table(text: &mut String, comparisons: &[Comparison], paper_rows: PaperRows) {
    let with_bdq: Vec<&Comparison> = comparisons.iter().filter(|c| c.get("bdq").is_some()).collect();
    let _ = writeln!(text, "| case | vs rule-based | vs DDQN-HVAC | vs setback | PMV viol. − rule-based | lux viol. | CO2 viol. | target |");
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|");
    let mut sums = [0.0; 3];
    let mut counts = [0usize; 3];
    for comparison in &with_bdq {
        let bdq = &comparison.get("bdq").expect("filtered").summary;
        let savings = [
            comparison.saved("bdq", "rule-based"),
            comparison.saved("bdq", "ddqn-hvac"),
            comparison.saved("bdq", "setback"),
        ];
        for (k, saving) in savings.iter().enumerate() {
            if let Some(saving) = saving {
                sums[k] += saving;
                counts[k] += 1;
            }
        }
        let pmv_points = comparison.get("rule-based").map(|rb| bdq.pmv.violation_rate - rb.summary.pmv.violation_rate);
        let comfort_kept = pmv_points.is_some_and(|p| p <= TARGET_PMV_POINTS)
            && bdq.illuminance.violation_rate <= TARGET_OTHER_VIOLATION
            && bdq.co2.violation_rate <= TARGET_OTHER_VIOLATION;
        let _ = writeln!(
            text,
            "| {} | {} | {} | {} | {} | {} | {} | comfort {} |",
            comparison.label(),
            signed_percent(savings[0]),
            signed_percent(savings[1]),
            signed_percent(savings[2]),
            pmv_points.map(|p| format!("{:+.1} points", 100.0 * p)).unwrap_or_else(|| "–".into()),
            percent(bdq.illuminance.violation_rate),
            percent(bdq.co2.violation_rate),
            if comfort_kept { "kept" } else { "**missed**" }
        );
    }
    let mean = |k: usize| (counts[k] > 0).then(|| sums[k] / counts[k] as f64);
    let (vs_rule, vs_ddqn) = (mean(0), mean(1));
    let met = vs_rule.is_some_and(|s| s >= TARGET_VS_RULE_BASED) && vs_ddqn.is_some_and(|s| s >= TARGET_VS_DDQN);
    let _ = writeln!(
        text,
        "| **average** | **{}** | **{}** | **{}** | | | | energy {} |",
        signed_percent(vs_rule),
        signed_percent(vs_ddqn),
        signed_percent(mean(2)),
        if met { "met" } else { "**missed**" }
    );
    if paper_rows == PaperRows::Without {
        return;
    }
    for (label, vs_rule, vs_ddqn) in paper::SAVINGS {
        let _ = writeln!(
            text,
            "| *paper, {label}* | {} | {} | – | | | | |",
            signed_percent(Some(vs_rule)),
            signed_percent(Some(vs_ddqn))
        );
    }
}

/// BDQ's greedy runs beside rule-based's, one row per sweep setting with
/// its months side by side (comparisons named `SETTING-MONTH`).
pub fn subsystem_table(text: &mut String, comparisons: &[Comparison]) {
    let mut settings: Vec<&str> = Vec::new();
    let mut months: Vec<&str> = Vec::new();
    for comparison in comparisons {
        let Some((setting, month)) = comparison.name.rsplit_once('-') else { continue };
        if !settings.contains(&setting) {
            settings.push(setting);
        }
        if !months.contains(&month) {
            months.push(month);
        }
    }
    let _ = write!(text, "| row |");
    for month in &months {
        let month = super::seeds::capitalised(month);
        let _ = write!(text, " {month} kWh | saved vs rule-based | PMV / lux / CO2 viol. |");
    }
    let _ = writeln!(text, "\n|---|{}", "---|---|---|".repeat(months.len()));
    for setting in settings {
        let _ = write!(text, "| {setting} |");
        for month in &months {
            let bdq = comparisons
                .iter()
                .find(|c| c.name == format!("{setting}-{month}"))
                .and_then(|c| Some((c, c.get("bdq")?)));
            match bdq {
                Some((comparison, bdq)) => {
                    let s = &bdq.summary;
                    let _ = write!(
                        text,
                        " {:.0} | {} | {:.1} / {:.1} / {:.1} % |",
                        s.energy_kwh,
                        signed_percent(comparison.saved("bdq", "rule-based")),
                        100.0 * s.pmv.violation_rate,
                        100.0 * s.illuminance.violation_rate,
                        100.0 * s.co2.violation_rate
                    );
                }
                None => {
                    let _ = write!(text, " – | – | – |");
                }
            }
        }
        let _ = writeln!(text);
    }
}

/// One row per main agent: its candidates, how many kept the limits on
/// each validation weather, and the one chosen.
pub fn selection_table(text: &mut String, selection: &BTreeMap<(String, String), Vec<Candidate>>) {
    let _ = writeln!(
        text,
        "| city | agent | candidates (runs) | within the limits on the first weather | on both | chosen | its energy / rule-based's | PMV viol. Jan / Jul |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|");
    for ((city, agent), candidates) in selection {
        let runs: std::collections::BTreeSet<&str> = candidates.iter().map(|c| c.run.as_str()).collect();
        let first = candidates.iter().filter(|c| c.outside_limits == 0.0).count();
        let both =
            candidates.iter().filter(|c| c.outside_limits == 0.0 && c.second_outside_limits == Some(0.0)).count();
        let Some(chosen) = candidates.iter().find(|c| c.rank == 1) else { continue };
        let _ = writeln!(
            text,
            "| {city} | {agent} | {} ({}) | {first} | {both} | {} at {} episodes | {:.4} | {} / {} |",
            candidates.len(),
            runs.len(),
            chosen.run,
            chosen.episodes,
            chosen.energy_vs_rule_based,
            percent(chosen.january_pmv_violation),
            percent(chosen.july_pmv_violation),
        );
    }
}

/// One row per main agent: how many seeds, how many episodes each, and the
/// wall time a run took.
pub fn training_table(text: &mut String, training: &BTreeMap<(String, String), Vec<TrainingRun>>) {
    let _ = writeln!(text, "| city | agent | seeds | episodes per run | wall time per run (EnergyPlus + learner) |");
    let _ = writeln!(text, "|---|---|---|---|---|");
    for ((city, agent), runs) in training {
        let episodes: Vec<usize> = runs.iter().map(|r| r.episodes.len()).collect();
        let walls: Vec<f64> = runs.iter().map(|r| r.episodes.iter().map(|e| e.wall_s).sum::<f64>()).collect();
        let range = |values: &[f64]| {
            let (lo, hi) = values.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            if (hi - lo).abs() < 0.5 {
                format!("{lo:.0}")
            } else {
                format!("{lo:.0}–{hi:.0}")
            }
        };
        let episodes_f: Vec<f64> = episodes.iter().map(|&e| e as f64).collect();
        let _ = writeln!(text, "| {city} | {agent} | {} | {} | {} s |", runs.len(), range(&episodes_f), range(&walls));
    }
}
