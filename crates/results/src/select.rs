//! `octopus select`: the pre-registered rule that picks the agent to ship
//! among a run's snapshots (experiments/README.md, "Choosing the agent"),
//! as a pure function over the snapshots' greedy rows on the validation
//! weather. Snapshots are ranked by how far they are outside the comfort
//! limits in all (the PMV violation above the month's limit, illuminance
//! and CO2 violations above 2 %), on the validation weather and, for those
//! measured on the second validation weather, there too; then by their
//! mean energy relative to the rule-based baseline's on the validation
//! weather. `scripts/experiments.sh` writes the tables and reads the
//! ranking; this is what it used to compute in awk, to the digit.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::{invalid, Error, Result};
use serde::Deserialize;

/// The illuminance and CO2 violation rates a snapshot may have at most.
pub const OTHER_VIOLATION_LIMIT: f64 = 0.02;

/// One snapshot greedy on one validation month (a row of `selection.csv`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SnapshotRow {
    pub run: String,
    pub episodes: String,
    pub period: String,
    pub energy_kwh: f64,
    pub pmv_violation: f64,
    pub illuminance_violation: f64,
    pub co2_violation: f64,
}

/// The rule-based baseline on one validation weather: its January and
/// July energy, and the PMV violation a snapshot may have in each (the
/// baseline's plus three points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub january: MonthLimits,
    pub july: MonthLimits,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonthLimits {
    pub rule_based_kwh: f64,
    pub pmv_violation: f64,
}

impl Limits {
    fn month(&self, period: &str) -> Result<&MonthLimits> {
        match period {
            "january" => Ok(&self.january),
            "july" => Ok(&self.july),
            other => invalid!("a selection row's period is january or july, not {other:?}"),
        }
    }

    /// How far `row` is outside these limits, summed over the three.
    fn outside(&self, row: &SnapshotRow) -> Result<f64> {
        let above = |value: f64, limit: f64| (value - limit).max(0.0);
        Ok(above(row.pmv_violation, self.month(&row.period)?.pmv_violation)
            + above(row.illuminance_violation, OTHER_VIOLATION_LIMIT)
            + above(row.co2_violation, OTHER_VIOLATION_LIMIT))
    }
}

/// One snapshot as ranked.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranked {
    pub run: String,
    pub episodes: String,
    pub january_kwh: f64,
    pub july_kwh: f64,
    pub pmv_violation: [f64; 2],
    pub illuminance_violation: [f64; 2],
    /// The higher month's.
    pub co2_violation: f64,
    /// The mean over both months of its energy over the rule-based's.
    pub energy_vs_rule_based: f64,
    pub outside_limits: f64,
    /// On the second validation weather, where it was measured there in both months.
    pub second_outside_limits: Option<f64>,
}

impl Ranked {
    /// What it is ranked by first: outside the limits on both weathers.
    fn all_outside(&self) -> f64 {
        self.outside_limits + self.second_outside_limits.unwrap_or(0.0)
    }
}

/// The snapshots measured in both validation months, best first.
pub fn rank(first: &[SnapshotRow], limits: &Limits, second: Option<(&[SnapshotRow], &Limits)>) -> Result<Vec<Ranked>> {
    let mut seconds: BTreeMap<(&str, &str), (f64, usize)> = BTreeMap::new();
    if let Some((rows, limits)) = second {
        for row in rows {
            let entry = seconds.entry((&row.run, &row.episodes)).or_default();
            entry.0 += limits.outside(row)?;
            entry.1 += 1;
        }
    }
    struct Months<'a> {
        rows: BTreeMap<&'a str, &'a SnapshotRow>,
        count: usize,
        score: f64,
        outside: f64,
    }
    let mut snapshots: BTreeMap<(&str, &str), Months> = BTreeMap::new();
    for row in first {
        let months = snapshots.entry((&row.run, &row.episodes)).or_insert_with(|| Months {
            rows: BTreeMap::new(),
            count: 0,
            score: 0.0,
            outside: 0.0,
        });
        months.rows.insert(&row.period, row);
        months.count += 1;
        months.score += row.energy_kwh / limits.month(&row.period)?.rule_based_kwh / 2.0;
        months.outside += limits.outside(row)?;
    }
    let mut ranked = Vec::new();
    for ((run, episodes), months) in snapshots {
        let (Some(january), Some(july)) = (months.rows.get("january"), months.rows.get("july")) else { continue };
        if months.count != 2 {
            continue;
        }
        ranked.push(Ranked {
            run: run.to_owned(),
            episodes: episodes.to_owned(),
            january_kwh: january.energy_kwh,
            july_kwh: july.energy_kwh,
            pmv_violation: [january.pmv_violation, july.pmv_violation],
            illuminance_violation: [january.illuminance_violation, july.illuminance_violation],
            co2_violation: january.co2_violation.max(july.co2_violation).max(0.0),
            energy_vs_rule_based: months.score,
            outside_limits: months.outside,
            second_outside_limits: seconds.get(&(run, episodes)).filter(|(_, n)| *n == 2).map(|(sum, _)| *sum),
        });
    }
    // By the values as the table shows them (four decimals), then by the
    // whole line, so that the order is the table's own.
    let shown = |value: f64| format!("{value:.4}").parse::<f64>().expect("a number");
    ranked.sort_by(|a, b| {
        shown(a.all_outside())
            .total_cmp(&shown(b.all_outside()))
            .then(shown(a.energy_vs_rule_based).total_cmp(&shown(b.energy_vs_rule_based)))
            .then_with(|| line(a).cmp(&line(b)))
    });
    Ok(ranked)
}

/// The ranking table's header.
pub const HEADER: &str = "rank,run,episodes,january_kwh,july_kwh,january_pmv_violation,july_pmv_violation,\
                          january_illuminance_violation,july_illuminance_violation,co2_violation,\
                          energy_vs_rule_based,outside_limits,second_outside_limits";

fn line(ranked: &Ranked) -> String {
    let second = ranked.second_outside_limits.map(|value| format!("{value:.4}")).unwrap_or_default();
    format!(
        "{},{},{:.1},{:.1},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{second}",
        ranked.run,
        ranked.episodes,
        ranked.january_kwh,
        ranked.july_kwh,
        ranked.pmv_violation[0],
        ranked.pmv_violation[1],
        ranked.illuminance_violation[0],
        ranked.illuminance_violation[1],
        ranked.co2_violation,
        ranked.energy_vs_rule_based,
        ranked.outside_limits
    )
}

/// The ranking as `selection-ranking.csv` holds it, best first.
pub fn table(ranked: &[Ranked]) -> String {
    let mut text = format!("{HEADER}\n");
    for (index, snapshot) in ranked.iter().enumerate() {
        let _ = writeln!(text, "{},{}", index + 1, line(snapshot));
    }
    text
}

/// `selection.csv`'s rows.
pub fn read_rows(path: &Path) -> Result<Vec<SnapshotRow>> {
    let mut reader = csv::Reader::from_path(path).map_err(Error::table(path))?;
    reader
        .deserialize()
        .collect::<std::result::Result<Vec<SnapshotRow>, _>>()
        .map_err(|source| Error::Selection { path: path.to_owned(), source })
}

/// `KWH,LIMIT`, as `octopus select --january` takes it.
impl std::str::FromStr for MonthLimits {
    type Err = String;

    fn from_str(text: &str) -> std::result::Result<MonthLimits, String> {
        let parts: Vec<&str> = text.split([',', ' ']).filter(|part| !part.is_empty()).collect();
        let number = |part: &str| part.parse::<f64>().map_err(|e| format!("{part:?}: {e}"));
        match parts.as_slice() {
            [kwh, pmv] => Ok(MonthLimits { rule_based_kwh: number(kwh)?, pmv_violation: number(pmv)? }),
            _ => Err(format!("KWH,PMV_LIMIT (two numbers), not {text:?}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(run: &str, episodes: &str, period: &str, kwh: f64, pmv: f64, lux: f64) -> SnapshotRow {
        SnapshotRow {
            run: run.into(),
            episodes: episodes.into(),
            period: period.into(),
            energy_kwh: kwh,
            pmv_violation: pmv,
            illuminance_violation: lux,
            co2_violation: 0.0,
        }
    }

    const LIMITS: Limits = Limits {
        january: MonthLimits { rule_based_kwh: 2000.0, pmv_violation: 0.05 },
        july: MonthLimits { rule_based_kwh: 1000.0, pmv_violation: 0.03 },
    };

    #[test]
    fn comfort_first_then_energy_and_only_snapshots_with_both_months() {
        let rows = [
            // a: frugal but 1 point over the January PMV limit.
            row("a", "40", "january", 1000.0, 0.06, 0.0),
            row("a", "40", "july", 400.0, 0.0, 0.0),
            // b: within, more energy.
            row("b", "40", "january", 1600.0, 0.05, 0.0),
            row("b", "40", "july", 600.0, 0.03, 0.02),
            // c: within, less energy than b.
            row("c", "44", "january", 1500.0, 0.0, 0.0),
            row("c", "44", "july", 600.0, 0.0, 0.0),
            // d: one month only.
            row("d", "40", "january", 100.0, 0.0, 0.0),
        ];
        let ranked = rank(&rows, &LIMITS, None).unwrap();
        let order: Vec<&str> = ranked.iter().map(|r| r.run.as_str()).collect();
        assert_eq!(order, ["c", "b", "a"]);
        assert!((ranked[0].energy_vs_rule_based - (1500.0 / 2000.0 + 600.0 / 1000.0) / 2.0).abs() < 1e-12);
        assert!((ranked[2].outside_limits - 0.01).abs() < 1e-12);
    }

    #[test]
    fn the_second_weather_counts_only_where_both_its_months_were_measured() {
        let rows = [
            row("b", "40", "january", 1600.0, 0.0, 0.0),
            row("b", "40", "july", 600.0, 0.0, 0.0),
            row("c", "44", "january", 1500.0, 0.0, 0.0),
            row("c", "44", "july", 600.0, 0.0, 0.0),
        ];
        // c breaks the lux limit on the second weather; b was measured there in one month only.
        let second = [
            row("c", "44", "january", 0.0, 0.0, 0.12),
            row("c", "44", "july", 0.0, 0.0, 0.0),
            row("b", "40", "july", 0.0, 0.5, 0.0),
        ];
        let ranked = rank(&rows, &LIMITS, Some((&second, &LIMITS))).unwrap();
        assert_eq!(ranked[0].run, "b");
        assert_eq!(ranked[0].second_outside_limits, None);
        assert!((ranked[1].second_outside_limits.unwrap() - 0.1).abs() < 1e-12);
        assert!(table(&ranked).lines().nth(1).unwrap().ends_with(",0.0000,"), "{}", table(&ranked));
    }

    /// Guards the port from awk: the committed rankings of the four main
    /// selections, from their committed tables and the rule-based
    /// baseline's limits on the validation weathers (`limits.csv`).
    #[test]
    fn the_committed_main_rankings_are_what_rank_writes_from_their_tables() {
        let data =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../energyplus_models/octopus_office/results/data/selection");
        let text = std::fs::read_to_string(data.join("limits.csv")).unwrap();
        let mut limits: BTreeMap<(String, String), MonthLimits> = BTreeMap::new();
        for line in text.lines().skip(1) {
            let fields: Vec<&str> = line.split(',').collect();
            let month =
                MonthLimits { rule_based_kwh: fields[3].parse().unwrap(), pmv_violation: fields[4].parse().unwrap() };
            limits.insert((format!("{}-{}", fields[0], fields[2]), fields[1].to_owned()), month);
        }
        let on = |city: &str, seed: &str| Limits {
            january: limits[&(format!("{city}-{seed}"), "january".to_owned())],
            july: limits[&(format!("{city}-{seed}"), "july".to_owned())],
        };
        for name in ["chicago-bdq", "chicago-ddqn-hvac", "merced-bdq", "merced-ddqn-hvac"] {
            let city = name.split('-').next().unwrap();
            let first = read_rows(&data.join(format!("{name}.csv"))).unwrap();
            let second = read_rows(&data.join(format!("{name}-second.csv"))).unwrap();
            let ranked = rank(&first, &on(city, "1000001"), Some((&second, &on(city, "1000002")))).unwrap();
            let committed = std::fs::read_to_string(data.join(format!("{name}-ranking.csv"))).unwrap();
            assert!(table(&ranked) == committed, "{name}: the ranking differs from the committed one");
        }
    }
}
