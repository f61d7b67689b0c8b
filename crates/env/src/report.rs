//! What a run leaves behind: the paper's table row (printed, `summary.json`,
//! `summary.csv`) and the per-step CSV.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use octopus_building::{ComfortStats, RoleMap, StepRecord, Summary};
use octopus_cosim::SessionSummary;
use serde_json::json;

/// Where a run came from, for the report.
pub struct RunInfo<'a> {
    pub model: &'a str,
    pub weather: &'a str,
    pub period: &'a str,
    pub controller: &'a str,
    pub mode: &'static str,
    pub energyplus: Option<String>,
    pub dir: &'a Path,
    /// Where the wall time went, when Octopus spawned EnergyPlus itself.
    pub timing: Option<crate::simulation::Timing>,
}

impl<'a> RunInfo<'a> {
    /// The report of a simulation Octopus ran itself; `period` is the
    /// outcome's [`Outcome::period_label`](crate::simulation::Outcome::period_label).
    pub fn of<P>(
        outcome: &'a crate::simulation::Outcome<P>,
        model: &'a str,
        period: &'a str,
        mode: &'static str,
    ) -> RunInfo<'a> {
        RunInfo {
            model,
            weather: &outcome.weather_label,
            period,
            controller: &outcome.controller_label,
            mode,
            energyplus: Some(outcome.energyplus.version.to_string()),
            dir: &outcome.dir,
            timing: Some(outcome.timing),
        }
    }
}

fn comfort_json(stats: &ComfortStats) -> serde_json::Value {
    json!({ "mean": stats.mean, "std": stats.std, "violation_rate": stats.violation_rate, "occupied_steps": stats.steps })
}

pub fn summary_json(info: &RunInfo<'_>, summary: &Summary, session: &SessionSummary) -> serde_json::Value {
    let mut json = json!({
        "model": info.model,
        "weather": info.weather,
        "period": info.period,
        "controller": info.controller,
        "mode": info.mode,
        "energyplus_version": info.energyplus,
        "dir": info.dir,
        "steps": summary.steps,
        "occupied_steps": summary.occupied_steps,
        "energy_kwh": summary.energy_kwh,
        "hvac_kwh": summary.hvac_kwh,
        "lights_kwh": summary.lights_kwh,
        "heating_kwh": summary.heating_kwh,
        "cooling_kwh": summary.cooling_kwh,
        "fans_kwh": summary.fans_kwh,
        "pmv": comfort_json(&summary.pmv),
        "illuminance": comfort_json(&summary.illuminance),
        "co2": comfort_json(&summary.co2),
        "total_reward": summary.total_reward,
        "fallback_steps": summary.fallback_steps,
        "kpis": summary.kpis,
        "exchanges": session.exchanges,
        "clamped": session.clamped,
        "session_wall_s": session.wall.as_secs_f64(),
        "timing": info.timing.map(|t| json!({
            "prepare_s": t.prepare_s,
            "until_connected_s": t.until_connected_s,
            "session_s": t.session_s,
            "after_session_s": t.after_session_s,
            "transport": t.transport,
            "pinned_cpu": t.pinned_cpu,
            "pin": t.pin_reason,
            "handoff": t.handoff,
        })),
    });
    // Where the mapping reads several zones: each one's comfort and
    // discomfort, and their area-weighted means.
    if !summary.zones.is_empty() {
        json["zones"] = summary
            .zones
            .iter()
            .map(|zone| {
                json!({
                    "zone": zone.kpis.zone,
                    "area_m2": zone.area_m2,
                    "tdis_kh": zone.kpis.tdis_kh,
                    "idis_ppmh": zone.kpis.idis_ppmh,
                    "pmv": zone.pmv.as_ref().map(comfort_json),
                    "illuminance": zone.illuminance.as_ref().map(comfort_json),
                    "co2": zone.co2.as_ref().map(comfort_json),
                })
            })
            .collect();
    }
    if let Some(weighted) = &summary.area_weighted {
        json["area_weighted"] = json!({
            "tdis_kh": weighted.tdis_kh,
            "pmv_violation_rate": weighted.pmv_violation_rate,
            "illuminance_violation_rate": weighted.illuminance_violation_rate,
            "co2_violation_rate": weighted.co2_violation_rate,
        });
    }
    json
}

/// The table row as text.
pub fn table(info: &RunInfo<'_>, summary: &Summary, session: &SessionSummary) -> String {
    let row = |name: &str, unit: &str, stats: &ComfortStats, digits: usize| {
        format!(
            "  {name:<12} mean {:>8.digits$} {unit:<4} std {:>7.digits$}   violation {:>5.1} %\n",
            stats.mean,
            stats.std,
            100.0 * stats.violation_rate
        )
    };
    let mut text = format!(
        "octopus {}: {} | {} | {} | {}\n  steps {} ({} occupied), {:.2} s co-simulated\n",
        info.mode,
        info.model,
        info.weather,
        info.period,
        info.controller,
        summary.steps,
        summary.occupied_steps,
        session.wall.as_secs_f64()
    );
    text.push_str(&row("PMV", "", &summary.pmv, 2));
    text.push_str(&row("illuminance", "lux", &summary.illuminance, 0));
    text.push_str(&row("CO2", "ppm", &summary.co2, 0));
    text.push_str(&format!(
        "  energy       {:.1} kWh (HVAC {:.1}: heating {:.1}, cooling {:.1}, fans {:.1}; lights {:.1})\n",
        summary.energy_kwh,
        summary.hvac_kwh,
        summary.heating_kwh,
        summary.cooling_kwh,
        summary.fans_kwh,
        summary.lights_kwh,
    ));
    if let Some(k) = &summary.kpis {
        text.push_str(&format!(
            "  BOPTEST KPIs tdis {:.2} K h, idis {:.0} ppm h, ener {:.3} kWh/m2, cost {:.3}/m2, emis {:.3} kg/m2, \
             pele {:.4} kW/m2, time_rat {:.1e}\n",
            k.tdis_kh, k.idis_ppmh, k.ener_kwh_m2, k.cost_per_m2, k.emis_kg_m2, k.pele_kw_m2, k.time_rat
        ));
    }
    for zone in &summary.zones {
        let mut line = format!("    zone {:<24}", zone.kpis.zone);
        if let Some(pmv) = &zone.pmv {
            line.push_str(&format!(" PMV {:>5.2} ({:>5.1} % outside)", pmv.mean, 100.0 * pmv.violation_rate));
        }
        if let Some(tdis) = zone.kpis.tdis_kh {
            line.push_str(&format!(" tdis {tdis:.2} K h"));
        }
        if let Some(idis) = zone.kpis.idis_ppmh {
            line.push_str(&format!(" idis {idis:.0} ppm h"));
        }
        text.push_str(&line);
        text.push('\n');
    }
    if let Some(weighted) = &summary.area_weighted {
        let percent = |rate: Option<f64>| rate.map_or_else(|| "–".to_owned(), |r| format!("{:.1} %", 100.0 * r));
        text.push_str(&format!(
            "  by floor area PMV outside {}, tdis {}\n",
            percent(weighted.pmv_violation_rate),
            weighted.tdis_kh.map_or_else(|| "–".to_owned(), |t| format!("{t:.2} K h"))
        ));
    }
    text.push_str(&format!("  output in {}\n", info.dir.display()));
    text
}

/// `summary.json`, `summary.csv` and `steps.csv` in `dir`.
pub fn write(
    dir: &Path,
    info: &RunInfo<'_>,
    summary: &Summary,
    session: &SessionSummary,
    roles: &RoleMap,
    records: &[StepRecord],
) -> Result<()> {
    let path = dir.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary_json(info, summary, session))? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;

    let path = dir.join("summary.csv");
    let mut csv = csv::Writer::from_path(&path).with_context(|| format!("cannot write {}", path.display()))?;
    csv.write_record([
        "model",
        "weather",
        "period",
        "controller",
        "steps",
        "occupied_steps",
        "energy_kwh",
        "hvac_kwh",
        "lights_kwh",
        "pmv_mean",
        "pmv_std",
        "pmv_violation_rate",
        "illuminance_mean",
        "illuminance_std",
        "illuminance_violation_rate",
        "co2_mean",
        "co2_std",
        "co2_violation_rate",
        "total_reward",
    ])?;
    let number = |x: f64| x.to_string();
    let mut row = vec![
        info.model.to_owned(),
        info.weather.to_owned(),
        info.period.to_owned(),
        info.controller.to_owned(),
        summary.steps.to_string(),
        summary.occupied_steps.to_string(),
        number(summary.energy_kwh),
        number(summary.hvac_kwh),
        number(summary.lights_kwh),
    ];
    for stats in [&summary.pmv, &summary.illuminance, &summary.co2] {
        row.extend([number(stats.mean), number(stats.std), number(stats.violation_rate)]);
    }
    row.push(number(summary.total_reward));
    csv.write_record(&row)?;
    csv.flush()?;

    let path = dir.join("steps.csv");
    let mut csv = csv::Writer::from_path(&path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut header = vec!["time_s".to_owned(), "datetime".to_owned(), "occupied".to_owned()];
    header.extend((0..roles.sensors.len()).map(|i| roles.sensor_column(i)));
    header.extend((0..roles.actuators.len()).map(|i| roles.actuator_column(i)));
    header.extend(
        [
            "illuminance_lux",
            "energy_kwh",
            "hvac_kwh",
            "lights_kwh",
            "thermal_penalty",
            "visual_penalty",
            "air_penalty",
            "reward",
        ]
        .map(str::to_owned),
    );
    csv.write_record(&header)?;
    // Field by field through one buffer: a string per value was most of
    // the time a month's report took (3000 rows of 40 values).
    let mut text = String::new();
    let mut field = |csv: &mut csv::Writer<std::fs::File>, value: &dyn std::fmt::Display| {
        text.clear();
        let _ = write!(text, "{value}");
        csv.write_field(&text)
    };
    for record in records {
        field(&mut csv, &record.time)?;
        field(&mut csv, &record.clock.format("%Y-%m-%d %H:%M:%S"))?;
        field(&mut csv, &u8::from(record.measures.occupied))?;
        for value in record.outputs.iter().chain(&record.applied) {
            field(&mut csv, value)?;
        }
        match record.measures.illuminance {
            Some(lux) => field(&mut csv, &lux)?,
            None => field(&mut csv, &"")?,
        }
        for value in [
            record.terms.energy_kwh,
            record.measures.hvac_kwh,
            record.measures.lights_kwh,
            record.terms.thermal,
            record.terms.visual,
            record.terms.air,
            record.terms.reward,
        ] {
            field(&mut csv, &value)?;
        }
        csv.write_record(None::<&[u8]>)?;
    }
    csv.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::NaiveDate;
    use octopus_building::{RewardTerms, Sensor, SensorWire, StepMeasures};

    fn stats(mean: f64, std: f64, violation_rate: f64) -> ComfortStats {
        ComfortStats { mean, std, violation_rate, steps: 2 }
    }

    fn summary() -> Summary {
        Summary {
            steps: 3,
            occupied_steps: 2,
            energy_kwh: 1.5,
            hvac_kwh: 1.25,
            lights_kwh: 0.25,
            heating_kwh: 1.0,
            cooling_kwh: 0.125,
            fans_kwh: 0.125,
            pmv: stats(-0.25, 0.125, 0.5),
            illuminance: stats(512.0, 3.0, 0.0),
            co2: stats(640.0, 20.0, 0.0),
            total_reward: -2.5,
            fallback_steps: 0,
            kpis: None,
            zones: Vec::new(),
            area_weighted: None,
        }
    }

    fn info(dir: &Path) -> RunInfo<'_> {
        RunInfo {
            model: "office",
            weather: "Chicago, IL",
            period: "1/9-1/9 2017",
            controller: "rule-based",
            mode: "run",
            energyplus: Some("25.2.0".into()),
            dir,
            timing: None,
        }
    }

    fn session() -> SessionSummary {
        SessionSummary {
            exchanges: 4,
            steps: 3,
            last_time: 2700.0,
            clamped: 1,
            wall: std::time::Duration::from_millis(250),
        }
    }

    #[test]
    fn the_table_row_in_every_form() {
        let dir = tempfile::tempdir().unwrap();
        let roles = RoleMap {
            actuators: vec![],
            sensors: [Sensor::Occupants, Sensor::Pmv]
                .map(|role| SensorWire { role, key: "K".into(), variable: "V".into() })
                .into(),
        };
        let start = NaiveDate::from_ymd_opt(2017, 1, 9).unwrap().and_hms_opt(0, 0, 0).unwrap();
        let records: Vec<StepRecord> = (1..=3)
            .map(|i| StepRecord {
                time: 900.0 * i as f64,
                clock: start + chrono::Duration::minutes(15 * i),
                outputs: vec![f64::from(i > 1), -0.25],
                applied: vec![],
                measures: StepMeasures { occupied: i > 1, hvac_kwh: 0.5, ..StepMeasures::default() },
                terms: RewardTerms { energy_kwh: 0.5, reward: -0.5, ..RewardTerms::default() },
            })
            .collect();
        write(dir.path(), &info(dir.path()), &summary(), &session(), &roles, &records).unwrap();

        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
        let cases = [
            ("steps", json!(3)),
            ("occupied_steps", json!(2)),
            ("energy_kwh", json!(1.5)),
            ("controller", json!("rule-based")),
            ("energyplus_version", json!("25.2.0")),
            ("exchanges", json!(4)),
            ("clamped", json!(1)),
            ("session_wall_s", json!(0.25)),
        ];
        for (key, value) in cases {
            assert_eq!(json[key], value, "{key}");
        }
        assert_eq!(json["pmv"], json!({ "mean": -0.25, "std": 0.125, "violation_rate": 0.5, "occupied_steps": 2 }));

        let csv = std::fs::read_to_string(dir.path().join("summary.csv")).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(lines[0].starts_with("model,weather,period,controller,steps,occupied_steps,energy_kwh,"));
        assert_eq!(
            lines[1],
            "office,\"Chicago, IL\",1/9-1/9 2017,rule-based,3,2,1.5,1.25,0.25,-0.25,0.125,0.5,512,3,0,640,20,0,-2.5"
        );

        let steps = std::fs::read_to_string(dir.path().join("steps.csv")).unwrap();
        let lines: Vec<&str> = steps.lines().collect();
        assert_eq!(lines[0], "time_s,datetime,occupied,occupants,pmv,illuminance_lux,energy_kwh,hvac_kwh,lights_kwh,thermal_penalty,visual_penalty,air_penalty,reward");
        assert_eq!(lines[1], "900,2017-01-09 00:15:00,0,0,-0.25,,0.5,0.5,0,0,0,0,-0.5");
        assert_eq!(lines.len(), 4);

        let table = table(&info(dir.path()), &summary(), &session());
        assert!(table.starts_with("octopus run: office | Chicago, IL | 1/9-1/9 2017 | rule-based\n  steps 3 (2 occupied), 0.25 s co-simulated\n"), "{table}");
        assert!(table.contains("  PMV          mean    -0.25      std    0.12   violation  50.0 %\n"), "{table}");
        assert!(
            table.contains("  energy       1.5 kWh (HVAC 1.2: heating 1.0, cooling 0.1, fans 0.1; lights 0.2)\n"),
            "{table}"
        );
    }
}
