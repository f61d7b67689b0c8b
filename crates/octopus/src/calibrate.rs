//! `octopus calibrate`: the paper's calibration. An N-factorial grid over a
//! few IDF fields, every point co-simulated under a controller on EnergyPlus
//! processes in parallel, and the points ranked against a target: measured
//! data (ASHRAE Guideline 14) or a controller run's summary statistics.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{bail, ensure, Context, Result};
use chrono::{Datelike, Duration, NaiveDateTime, Timelike};
use indicatif::{ProgressBar, ProgressStyle};
use octopus_building::{Sensor, StepRecord, Summary};
use octopus_calibrate::{FieldRef, Fit, Outcome, Parameter, Score, Target, HOURLY_LIMITS, MONTHLY_LIMITS};
use serde::Deserialize;

use crate::cli::{CalibrateArgs, ExchangeArgs};
use octopus_env::config::{
    load_model, weather_relative_to, ConfigFile, ControllerEntry, Model, PinChoice, TransportChoice,
};
use octopus_env::simulation::{simulate, Simulation};

/// The calibration file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    /// The model description whose IDF is calibrated (relative to this file).
    model: PathBuf,
    /// The controller every point runs under (default the rule-based
    /// baseline); an agent's checkpoint relative to this file.
    controller: Option<ControllerEntry>,
    #[serde(rename = "parameter")]
    parameters: Vec<ParameterEntry>,
    /// Summary-statistics targets, one run per case and point.
    #[serde(rename = "case", default)]
    cases: Vec<CaseEntry>,
    /// Or measured data.
    measured: Option<MeasuredEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterEntry {
    name: String,
    object_type: String,
    /// One object's name, or several (`objects`) that take the value together.
    object: Option<String>,
    objects: Option<Vec<String>>,
    /// A 1-based position (the name is 1) or an IDD field name; or a list.
    field: FieldEntry,
    values: Vec<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum FieldEntry {
    One(OneField),
    Many(Vec<OneField>),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum OneField {
    Position(usize),
    Name(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseEntry {
    weather: String,
    period: String,
    pmv_mean: Option<TargetEntry>,
    pmv_violation: Option<TargetEntry>,
    illuminance_mean: Option<TargetEntry>,
    co2_mean: Option<TargetEntry>,
    energy_kwh: Option<TargetEntry>,
}

/// `{ value, tolerance }` or `{ min, max }` (either bound alone too);
/// `aim = true` ranks by it without counting a miss.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetEntry {
    value: Option<f64>,
    tolerance: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    #[serde(default)]
    aim: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MeasuredEntry {
    weather: String,
    period: String,
    /// Hourly rows: `time` (the end of the hour, `YYYY-MM-DD HH:MM`), and
    /// `indoor_temperature` (°C) and/or `energy_kwh`.
    csv: PathBuf,
}

/// What `octopus calibrate` is asked to do.
pub struct CalibrateRequest {
    pub file: PathBuf,
    pub out: PathBuf,
    pub jobs: usize,
    pub progress: bool,
    /// How each point's EnergyPlus runs, and whether each job keeps to a CPU of its own.
    pub exchange: ExchangeArgs,
}

/// One criterion, checked on one case's run.
#[derive(Debug, Clone)]
struct Criterion {
    name: String,
    target: Target,
    aim: bool,
    statistic: fn(&Summary) -> f64,
}

/// One simulation per point: the weather, the period, and how to score it.
#[derive(Debug, Clone)]
struct Case {
    label: String,
    weather: String,
    period: String,
    criteria: Vec<Criterion>,
}

/// Hourly measured data.
#[derive(Debug, Clone, Default)]
struct Measured {
    hours: Vec<NaiveDateTime>,
    temperature: Option<Vec<f64>>,
    energy: Option<Vec<f64>>,
}

/// The ranked grid, as `calibrate` writes it.
pub struct Calibrated {
    pub points: usize,
    pub failed: usize,
    pub best: Vec<(String, String)>,
    pub markdown: String,
    /// Points some of whose steps the rule book answered (their agent failed).
    pub fell_back: usize,
}

pub async fn command(args: CalibrateArgs) -> Result<()> {
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(usize::from).unwrap_or(1));
    let started = std::time::Instant::now();
    let calibrated = calibrate(CalibrateRequest {
        file: args.file.clone(),
        out: args.out.clone(),
        jobs,
        progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
        exchange: args.exchange.clone(),
    })
    .await?;
    print!("{}", calibrated.markdown.lines().take(7).collect::<Vec<_>>().join("\n") + "\n");
    if calibrated.fell_back > 0 {
        eprintln!(
            "octopus calibrate: the controller failed in {} of {} points, and the rule book answered those steps; \
             ranking.csv's fallback_steps counts them (--fallback none stops such a point instead)",
            calibrated.fell_back, calibrated.points
        );
    }
    println!(
        "octopus calibrate: {} points ({} failed) in {:.1} s; best: {}; ranking and best.idf in {}",
        calibrated.points,
        calibrated.failed,
        started.elapsed().as_secs_f64(),
        calibrated.best.iter().map(|(name, value)| format!("{name} = {value}")).collect::<Vec<_>>().join(", "),
        args.out.display()
    );
    Ok(())
}

/// Whether the calibration file's controller is a trained agent, which
/// the `octopus-agents` binary runs. A file that cannot be read says no:
/// `calibrate` then reports why.
pub fn runs_an_agent(file: &Path) -> bool {
    #[derive(Deserialize)]
    struct ControllerOnly {
        controller: Option<ControllerEntry>,
    }
    std::fs::read_to_string(file)
        .ok()
        .and_then(|text| toml::from_str::<ControllerOnly>(&text).ok())
        .and_then(|file| file.controller)
        .is_some_and(|controller| controller.is_an_agent())
}

pub async fn calibrate(request: CalibrateRequest) -> Result<Calibrated> {
    let CalibrateRequest { file, out, jobs, progress, exchange } = request;
    let mut config = ConfigFile::default();
    config.choose(exchange.choices(), TransportChoice::Auto);
    // Each job keeps to a CPU of its own (below), not to the one exchange
    // CPU; so no point's session spins for a CPU of its own either.
    let job_cpus = match config.energyplus.pin.unwrap_or_default() {
        PinChoice::Off => None,
        _ => Some(octopus_cosim::affinity::allowed_cpus()),
    };
    config.energyplus.pin = Some(PinChoice::Off);
    let text = std::fs::read_to_string(&file).with_context(|| format!("cannot read {}", file.display()))?;
    let spec: CalibrationFile =
        toml::from_str(&text).with_context(|| format!("invalid calibration file {}", file.display()))?;
    let base = file.parent().unwrap_or(Path::new("."));
    let model = load_model(&base.join(&spec.model))?;
    let idf = std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
    let parameters = spec.parameters.iter().map(parameter).collect::<Result<Vec<_>>>()?;
    ensure!(!parameters.is_empty(), "{}: no [[parameter]] to vary", file.display());
    let (cases, measured) = match (&spec.measured, spec.cases.is_empty()) {
        (Some(entry), true) => {
            let measured = read_measured(&base.join(&entry.csv))?;
            let case = Case {
                label: "measured".into(),
                weather: weather_relative_to(base, &entry.weather),
                period: entry.period.clone(),
                criteria: vec![],
            };
            (vec![case], Some(measured))
        }
        (None, false) => (spec.cases.iter().map(|c| case(base, c)).collect::<Result<Vec<_>>>()?, None),
        _ => bail!("{}: give either [[case]] targets or one [measured] data set", file.display()),
    };
    let mut controller = spec.controller.clone().unwrap_or(ControllerEntry::RuleBased);
    // An agent's checkpoint, like the model, is named relative to this file.
    if let Some(checkpoint) = controller.checkpoint_mut() {
        *checkpoint = base.join(&*checkpoint);
    }

    let energyplus = octopus_cosim::EnergyPlus::locate(None).await?;
    let idd = energyplus
        .binary
        .canonicalize()
        .ok()
        .and_then(|b| std::fs::read_to_string(b.parent()?.join("Energy+.idd")).ok());
    let points = octopus_calibrate::grid(&parameters);
    // A misspelt object or field fails every point: say so once, now.
    octopus_calibrate::apply(&idf, &parameters, &points[0], idd.as_deref())
        .with_context(|| format!("{}: a parameter does not fit {}", file.display(), model.idf.display()))?;
    ensure!(!out.exists() || out.read_dir()?.next().is_none(), "{} is not empty", out.display());
    std::fs::create_dir_all(out.join("points")).with_context(|| format!("cannot create {}", out.display()))?;
    eprintln!(
        "octopus calibrate: {} points ({}) × {} case(s), {jobs} at a time, in {}",
        points.len(),
        parameters.iter().map(|p| format!("{} {}", p.name, p.values.len())).collect::<Vec<_>>().join(" × "),
        cases.len(),
        out.display()
    );

    let bar = if progress { ProgressBar::new(points.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(ProgressStyle::with_template("grid {bar:30} {pos}/{len} points {msg}").expect("a valid template"));
    let shared = Arc::new(Shared {
        idf,
        idd,
        parameters: parameters.clone(),
        model,
        cases,
        measured,
        controller,
        out: out.clone(),
        config,
    });
    let limit = Arc::new(tokio::sync::Semaphore::new(jobs.max(1)));
    let free_cpus = Arc::new(std::sync::Mutex::new(job_cpus.unwrap_or_default()));
    let mut tasks = tokio::task::JoinSet::new();
    for (index, point) in points.iter().cloned().enumerate() {
        let (shared, limit, free_cpus) = (shared.clone(), limit.clone(), free_cpus.clone());
        tasks.spawn(async move {
            let permit = limit.acquire_owned().await.expect("the semaphore stays open");
            // A thread and a runtime of its own per point: a run through
            // the API blocks the thread it runs from on its worker's turn.
            let job_point = point.clone();
            let result = tokio::task::spawn_blocking(move || {
                let (_permit, point) = (permit, job_point);
                let cpu = free_cpus.lock().unwrap_or_else(|p| p.into_inner()).pop();
                let _pinned = cpu.and_then(octopus_env::simulation::PinnedThread::to);
                let result = tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                    .context("cannot start a runtime for a grid point")
                    .and_then(|runtime| runtime.block_on(run_point(&shared, index, &point)));
                if let Some(cpu) = cpu {
                    free_cpus.lock().unwrap_or_else(|p| p.into_inner()).push(cpu);
                }
                result.map_err(|e| format!("{e:#}"))
            })
            .await
            .unwrap_or_else(|panic| Err(format!("the point's thread panicked: {panic}")));
            Outcome { point, result }
        });
    }
    let mut outcomes = Vec::with_capacity(points.len());
    while let Some(outcome) = tasks.join_next().await {
        let outcome = outcome.context("a grid point's task panicked")?;
        if let Err(error) = &outcome.result {
            bar.suspend(|| {
                eprintln!("octopus calibrate: point {:?} failed: {error}", values(&parameters, &outcome.point))
            });
        }
        outcomes.push(outcome);
        bar.inc(1);
    }
    bar.finish_and_clear();

    let ranked = octopus_calibrate::rank(outcomes);
    let failed = ranked.iter().filter(|o| o.result.is_err()).count();
    let csv = octopus_calibrate::table_csv(&parameters, &ranked);
    let markdown = octopus_calibrate::table_markdown(&parameters, &ranked);
    write(&out.join("ranking.csv"), &csv)?;
    write(&out.join("ranking.md"), &markdown)?;
    let best = ranked
        .first()
        .filter(|o| o.result.is_ok())
        .with_context(|| format!("every grid point failed; see {}", out.display()))?;
    let best_idf = octopus_calibrate::apply(&shared.idf, &parameters, &best.point, shared.idd.as_deref())?;
    write(&out.join("best.idf"), &best_idf)?;
    let fell_back = ranked.iter().filter(|o| o.result.as_ref().is_ok_and(|score| score.fallback_steps > 0)).count();
    Ok(Calibrated { points: ranked.len(), failed, best: values(&parameters, &best.point), markdown, fell_back })
}

struct Shared {
    idf: String,
    idd: Option<String>,
    parameters: Vec<Parameter>,
    model: Model,
    cases: Vec<Case>,
    measured: Option<Measured>,
    controller: ControllerEntry,
    out: PathBuf,
    /// Transport, pinning and fallback, as the command line chose.
    config: ConfigFile,
}

fn values(parameters: &[Parameter], point: &[usize]) -> Vec<(String, String)> {
    parameters.iter().zip(point).map(|(p, &v)| (p.name.clone(), p.values[v].clone())).collect()
}

/// Simulates one grid point in each case and scores it.
async fn run_point(shared: &Shared, index: usize, point: &[usize]) -> Result<Score> {
    let dir = shared.out.join("points").join(format!("{index:04}"));
    std::fs::create_dir_all(&dir)?;
    let text = octopus_calibrate::apply(&shared.idf, &shared.parameters, point, shared.idd.as_deref())?;
    let idf = dir.join("model.idf");
    write(&idf, &text)?;
    let model = Model { idf, ..shared.model.clone() };
    let mut score = Score::default();
    for case in &shared.cases {
        let outcome = simulate(
            Simulation {
                config: shared.config.clone(),
                model: model.clone(),
                weather: case.weather.clone(),
                weather_variation: None,
                period: Some(case.period.clone()),
                dir: dir.join(&case.label),
                energyplus: None,
                record: None,
                connect_timeout_s: None,
                read_timeout_s: None,
            },
            shared.controller.clone(),
        )
        .await?;
        let summary = outcome.controller.summary();
        score.fallback_steps += summary.fallback_steps;
        // Each point's runs say what `run` would of them, the fallback's
        // steps included, beside EnergyPlus's output.
        let period = outcome.period_label();
        let info = octopus_env::report::RunInfo::of(&outcome, &shared.model.name, &period, "calibrate");
        let json = octopus_env::report::summary_json(&info, &summary, &outcome.session);
        write(&outcome.dir.join("summary.json"), &(serde_json::to_string_pretty(&json)? + "\n"))?;
        for criterion in &case.criteria {
            let name = format!("{} {}", case.label, criterion.name);
            let simulated = (criterion.statistic)(&summary);
            score.criteria.push((name.clone(), simulated, criterion.target.ratio(simulated)));
            if criterion.aim {
                score.aims.push(name);
            }
        }
        if let Some(measured) = &shared.measured {
            let roles = &outcome.controller.setup().roles;
            score.criteria.extend(measured_criteria(measured, outcome.controller.records(), roles)?);
        }
    }
    Ok(score)
}

/// Guideline 14 criteria of a run against measured data: hourly zone
/// temperature and energy, and monthly energy where the data span two
/// months or more. The value shown is CV(RMSE); the ratio takes NMBE in too.
fn measured_criteria(
    measured: &Measured,
    records: &[StepRecord],
    roles: &octopus_building::RoleMap,
) -> Result<Vec<(String, f64, f64)>> {
    let temperature_index = roles.sensor_index(Sensor::IndoorTemperature);
    let mut hourly: BTreeMap<NaiveDateTime, (f64, f64, u32)> = BTreeMap::new();
    for record in records {
        let entry = hourly.entry(hour_ending(record.clock)).or_default();
        entry.0 += temperature_index.map(|i| record.outputs[i]).unwrap_or(f64::NAN);
        entry.1 += record.measures.energy_kwh();
        entry.2 += 1;
    }
    let simulated = |hour: &NaiveDateTime| hourly.get(hour).copied();
    let mut criteria = Vec::new();
    let mut add = |name: &str, fit: Option<Fit>, limits| {
        if let Some(fit) = fit {
            criteria.push((format!("{name} CV(RMSE) %"), fit.cvrmse, fit.ratio(limits)));
        }
    };
    let missing = measured.hours.iter().find(|h| simulated(h).is_none());
    if let Some(hour) = missing {
        bail!("the measured data have hour {hour}, which the run period does not");
    }
    if let Some(temperature) = &measured.temperature {
        ensure!(temperature_index.is_some(), "the model maps no indoor_temperature sensor to compare with");
        let sim: Vec<f64> =
            measured.hours.iter().map(|h| simulated(h).map(|(t, _, n)| t / f64::from(n)).unwrap_or(f64::NAN)).collect();
        add("hourly temperature", octopus_calibrate::fit(temperature, &sim)?, HOURLY_LIMITS);
    }
    if let Some(energy) = &measured.energy {
        let sim: Vec<f64> =
            measured.hours.iter().map(|h| simulated(h).map(|(_, e, _)| e).unwrap_or(f64::NAN)).collect();
        add("hourly energy", octopus_calibrate::fit(energy, &sim)?, HOURLY_LIMITS);
        let mut months: BTreeMap<(i32, u32), (f64, f64)> = BTreeMap::new();
        for ((hour, m), s) in measured.hours.iter().zip(energy).zip(&sim) {
            let month = hour_start(*hour);
            let entry = months.entry((month.year(), month.month())).or_default();
            entry.0 += m;
            entry.1 += s;
        }
        let (m, s): (Vec<f64>, Vec<f64>) = months.values().copied().unzip();
        add("monthly energy", octopus_calibrate::fit(&m, &s)?, MONTHLY_LIMITS);
    }
    Ok(criteria)
}

/// The end of the hour a step that ended at `clock` falls in.
fn hour_ending(clock: NaiveDateTime) -> NaiveDateTime {
    let start = hour_start(clock);
    start + Duration::hours(1)
}

/// The start of the hour that ends at or after `clock` (00:15 … 01:00 → 00:00).
fn hour_start(clock: NaiveDateTime) -> NaiveDateTime {
    let before = clock - Duration::seconds(1);
    before.date().and_hms_opt(before.hour(), 0, 0).expect("a whole hour exists")
}

fn read_measured(path: &Path) -> Result<Measured> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("cannot read measured data {}", path.display()))?;
    let headers = reader.headers()?.clone();
    let column = |name: &str| headers.iter().position(|h| h.trim() == name);
    let time = column("time").with_context(|| format!("{}: no `time` column", path.display()))?;
    let (temperature, energy) = (column("indoor_temperature"), column("energy_kwh"));
    ensure!(
        temperature.is_some() || energy.is_some(),
        "{}: needs an `indoor_temperature` or an `energy_kwh` column",
        path.display()
    );
    let mut measured =
        Measured { temperature: temperature.map(|_| vec![]), energy: energy.map(|_| vec![]), ..Measured::default() };
    for (line, row) in reader.records().enumerate() {
        let row = row?;
        let at = |index: usize| row.get(index).unwrap_or("").trim().to_owned();
        let hour = NaiveDateTime::parse_from_str(&at(time), "%Y-%m-%d %H:%M").with_context(|| {
            format!("{} row {}: time {:?} is not YYYY-MM-DD HH:MM", path.display(), line + 2, at(time))
        })?;
        measured.hours.push(hour);
        for (index, series) in [(temperature, &mut measured.temperature), (energy, &mut measured.energy)] {
            if let (Some(index), Some(series)) = (index, series.as_mut()) {
                series.push(at(index).parse().with_context(|| {
                    format!("{} row {}: {:?} is not a number", path.display(), line + 2, at(index))
                })?);
            }
        }
    }
    ensure!(measured.hours.len() >= 2, "{}: fewer than two hourly rows", path.display());
    Ok(measured)
}

fn parameter(entry: &ParameterEntry) -> Result<Parameter> {
    let objects = match (&entry.object, &entry.objects) {
        (Some(one), None) => vec![one.clone()],
        (None, Some(many)) if !many.is_empty() => many.clone(),
        _ => bail!("parameter {:?}: give `object` or a non-empty `objects`", entry.name),
    };
    let to_ref = |field: &OneField| match field {
        OneField::Position(n) => FieldRef::Position(*n),
        OneField::Name(name) => FieldRef::Name(name.clone()),
    };
    let fields = match &entry.field {
        FieldEntry::One(one) => vec![to_ref(one)],
        FieldEntry::Many(many) => many.iter().map(to_ref).collect(),
    };
    let values = entry
        .values
        .iter()
        .map(|value| match value {
            toml::Value::String(text) => Ok(text.clone()),
            toml::Value::Integer(n) => Ok(n.to_string()),
            toml::Value::Float(x) => Ok(x.to_string()),
            other => bail!("parameter {:?}: value {other} is neither a number nor a string", entry.name),
        })
        .collect::<Result<Vec<_>>>()?;
    ensure!(!values.is_empty() && !fields.is_empty(), "parameter {:?} needs a field and values", entry.name);
    Ok(Parameter { name: entry.name.clone(), class: entry.object_type.clone(), objects, fields, values })
}

/// A case's statistic: its name, its target if the case sets one, and how
/// to read it from a run's summary.
type Statistic<'a> = (&'static str, &'a Option<TargetEntry>, fn(&Summary) -> f64);

fn case(base: &Path, entry: &CaseEntry) -> Result<Case> {
    let label = format!("{} {}", entry.weather, entry.period);
    let statistics: [Statistic<'_>; 5] = [
        ("PMV mean", &entry.pmv_mean, |s| s.pmv.mean),
        ("PMV violation", &entry.pmv_violation, |s| s.pmv.violation_rate),
        ("illuminance mean", &entry.illuminance_mean, |s| s.illuminance.mean),
        ("CO2 mean", &entry.co2_mean, |s| s.co2.mean),
        ("energy kWh", &entry.energy_kwh, |s| s.energy_kwh),
    ];
    let mut criteria = Vec::new();
    for (name, target, statistic) in statistics {
        let Some(target) = target else { continue };
        let parsed = match (target.value, target.tolerance, target.min, target.max) {
            (Some(value), Some(tolerance), None, None) if tolerance > 0.0 => Target::Near { value, tolerance },
            (None, None, min, max) if min.is_some() || max.is_some() => {
                let (min, max) = (min.unwrap_or(0.0), max.unwrap_or(f64::MAX));
                ensure!(min < max, "case {label}: {name} has min {min} ≥ max {max}");
                Target::Within { min, max }
            }
            _ => bail!("case {label}: {name} needs `value` and a positive `tolerance`, or `min` and/or `max`"),
        };
        criteria.push(Criterion { name: name.into(), target: parsed, aim: target.aim, statistic });
    }
    ensure!(!criteria.is_empty(), "case {label} has no target");
    Ok(Case {
        label: label.replace(' ', "-"),
        weather: weather_relative_to(base, &entry.weather),
        period: entry.period.clone(),
        criteria,
    })
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::NaiveDate;

    #[test]
    fn steps_fall_in_the_hour_they_end_in() {
        let at = |h, m| NaiveDate::from_ymd_opt(2017, 1, 9).unwrap().and_hms_opt(h, m, 0).unwrap();
        let cases = [
            (at(0, 15), at(1, 0)),
            (at(1, 0), at(1, 0)),
            (at(1, 15), at(2, 0)),
            (at(23, 45), at(0, 0) + Duration::days(1)),
        ];
        for (clock, expected) in cases {
            assert_eq!(hour_ending(clock), expected, "{clock}");
        }
    }

    #[test]
    fn a_one_sided_or_empty_target_is_checked() {
        let entry: CaseEntry =
            toml::from_str("weather = \"chicago\"\nperiod = \"january\"\npmv_violation = { max = 0.05 }\n").unwrap();
        let case = case(Path::new("."), &entry).unwrap();
        assert_eq!(case.criteria[0].target, Target::Within { min: 0.0, max: 0.05 });
        let entry: CaseEntry =
            toml::from_str("weather = \"chicago\"\nperiod = \"january\"\npmv_mean = { value = -0.28 }\n").unwrap();
        let error = super::case(Path::new("."), &entry).unwrap_err().to_string();
        assert!(error.contains("needs `value` and a positive `tolerance`"), "{error}");
    }
}
