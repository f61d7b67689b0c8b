//! What a run leaves behind: the paper's table row (printed, `summary.json`,
//! `summary.csv`) and the per-step CSV.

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
}

fn comfort_json(stats: &ComfortStats) -> serde_json::Value {
    json!({ "mean": stats.mean, "std": stats.std, "violation_rate": stats.violation_rate, "occupied_steps": stats.steps })
}

pub fn summary_json(info: &RunInfo<'_>, summary: &Summary, session: &SessionSummary) -> serde_json::Value {
    json!({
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
        "pmv": comfort_json(&summary.pmv),
        "illuminance": comfort_json(&summary.illuminance),
        "co2": comfort_json(&summary.co2),
        "total_reward": summary.total_reward,
        "exchanges": session.exchanges,
        "clamped": session.clamped,
        "session_wall_s": session.wall.as_secs_f64(),
    })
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
        "  energy       {:.1} kWh (HVAC {:.1}, lights {:.1})\n  output in {}\n",
        summary.energy_kwh,
        summary.hvac_kwh,
        summary.lights_kwh,
        info.dir.display()
    ));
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
    header.extend(roles.sensors.iter().map(|s| s.role.name().to_owned()));
    header.extend(roles.actuators.iter().map(|a| format!("action_{}", a.role.name())));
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
    for record in records {
        let mut row = vec![record.time.to_string(), record.clock.format("%Y-%m-%d %H:%M:%S").to_string()];
        row.push(u8::from(record.measures.occupied).to_string());
        row.extend(record.outputs.iter().map(|v| v.to_string()));
        row.extend(record.applied.iter().map(|v| v.to_string()));
        row.push(record.measures.illuminance.map(|v| v.to_string()).unwrap_or_default());
        row.extend(
            [
                record.terms.energy_kwh,
                record.measures.hvac_kwh,
                record.measures.lights_kwh,
                record.terms.thermal,
                record.terms.visual,
                record.terms.air,
                record.terms.reward,
            ]
            .map(|v| v.to_string()),
        );
        csv.write_record(&row)?;
    }
    csv.flush()?;
    Ok(())
}
