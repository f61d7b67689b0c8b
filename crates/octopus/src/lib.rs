//! The `octopus` command: parses its arguments and configuration, then hands
//! plain runtime types to the library crates.

pub mod agent;
pub mod calibrate;
pub mod config;
pub mod report;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{bail, ensure, Context, Result};
use clap::{Args, Parser, Subcommand};
use octopus_building::{BuildingController, BuildingSetup, FixedPolicy, HourlyTemperature, InWireOrder, Policy, RuleBased};
use octopus_control::Setback;
use octopus_cosim::energyplus::{locate_validator_python, prepare_dir, serve_prepared};
use octopus_cosim::{EnergyPlus, ModelInput, RunPlan, Wiring};

use crate::config::{
    fixed_actuation, load_config, load_model, parse_period, seconds, session_options, ConfigFile, ControllerEntry,
    Model, Period, CALENDAR_YEAR,
};
use crate::report::RunInfo;

#[derive(Debug, Parser)]
#[command(name = "octopus", version, about = "Co-simulation controller for EnergyPlus buildings")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Spawn EnergyPlus and co-simulate to the end of the run period.
    Run(RunArgs),
    /// Prepare DIR and wait for an EnergyPlus that you start in it yourself.
    Serve(ServeArgs),
    /// Train an agent (bdq or ddqn-hvac) against EnergyPlus, episode after episode.
    Train(TrainArgs),
    /// Run a trained agent greedily and print the same table as `run`.
    Eval(EvalArgs),
    /// Run rule-based and trained agents on the same weather and period, side by side.
    Compare(CompareArgs),
    /// Calibrate a model: run a grid of parameter values and rank them against a target.
    Calibrate(CalibrateArgs),
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The calibration file (TOML): the model, [[parameter]]s, and [[case]] targets or [measured] data.
    pub file: PathBuf,
    /// The output folder (new or empty): ranking.csv, ranking.md, best.idf, points/.
    #[arg(long)]
    pub out: PathBuf,
    /// EnergyPlus processes at once (default one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// bdq (all four subsystems) or ddqn-hvac (the setpoint only).
    #[arg(long, value_parser = ["bdq", "ddqn-hvac"])]
    pub agent: String,
    /// A TOML configuration: [agent] hyperparameters, [training] weathers and periods.
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Episodes in all (a resumed run counts those already done).
    #[arg(long)]
    pub episodes: u64,
    /// The run's folder: episodes.csv, checkpoint/, one folder per episode.
    #[arg(long, conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in DIR from its last checkpoint.
    #[arg(long, value_name = "DIR")]
    pub resume: Option<PathBuf>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// The building, weather and period an evaluation runs on.
#[derive(Debug, Args)]
pub struct Scenario {
    /// A TOML configuration (model, weather, period, [reward]).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The model description (default the office).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Weather: chicago (default), merced, tucson, or an EPW file.
    #[arg(long)]
    pub weather: Option<String>,
    /// The run period: a month or M/D-M/D; default the IDF's own.
    #[arg(long)]
    pub period: Option<String>,
    /// Vary the weather as training does ([training.weather_variation]),
    /// with this seed; seeds from 1000000 on are never used in training.
    #[arg(long)]
    pub weather_seed: Option<u64>,
    /// The output folder; default under runs/.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A checkpoint folder written by `octopus train`.
    #[arg(long)]
    pub checkpoint: PathBuf,
    #[command(flatten)]
    pub scenario: Scenario,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The BDQ checkpoint.
    #[arg(long)]
    pub bdq: Option<PathBuf>,
    /// The DDQN-HVAC checkpoint.
    #[arg(long)]
    pub ddqn: Option<PathBuf>,
    #[command(flatten)]
    pub scenario: Scenario,
}

/// What both modes share: the building, the controller, the limits.
#[derive(Debug, Args)]
pub struct Common {
    /// A run configuration (TOML); command-line flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The model description: the IDF and what each exchanged value means.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The run period: a month (january) or M/D-M/D (1/9-1/13); default the IDF's own.
    #[arg(long)]
    pub period: Option<String>,
    /// Controller: rule-based (default), fixed (with --set), setback (two
    /// setpoints), or bdq / ddqn-hvac / agent (with --checkpoint).
    #[arg(long, value_parser = ["rule-based", "fixed", "setback", "bdq", "ddqn-hvac", "agent"])]
    pub controller: Option<String>,
    /// A trained agent's checkpoint folder, for --controller bdq.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// A fixed actuator value, ROLE=VALUE (heating_setpoint=21.5); repeat for more.
    #[arg(long = "set", value_name = "ROLE=VALUE")]
    pub set: Vec<String>,
    /// The EnergyPlus binary (else $ENERGYPLUS, the project venv, PATH).
    #[arg(long)]
    pub energyplus: Option<PathBuf>,
    /// Seconds to wait for EnergyPlus to connect.
    #[arg(long)]
    pub connect_timeout: Option<f64>,
    /// Seconds to wait for EnergyPlus's first message (its warm-up runs before it).
    #[arg(long)]
    pub first_message_timeout: Option<f64>,
    /// Seconds to wait for each message after the first.
    #[arg(long)]
    pub read_timeout: Option<f64>,
    /// Record every exchanged line to this trace file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Put time stamps in the trace.
    #[arg(long, requires = "record")]
    pub record_timestamps: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub common: Common,
    /// Weather: chicago (default), merced (Travis AFB, the stand-in for the paper's Merced), tucson (hotter and drier), or an EPW file.
    #[arg(long)]
    pub weather: Option<String>,
    /// The run's output folder (new or empty); default runs/<model>-<time>.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub common: Common,
    /// The weather to name in the printed EnergyPlus command: chicago
    /// (default), merced, tucson, or an EPW file.
    #[arg(long)]
    pub weather: Option<String>,
    /// The folder (new or empty) to start EnergyPlus in.
    #[arg(long)]
    pub workdir: PathBuf,
}

/// Default patience for EnergyPlus to connect: sizing and the first warm-up
/// day run before it does.
const DEFAULT_CONNECT_TIMEOUT_S: f64 = 300.0;
/// In serve mode a person starts EnergyPlus, so wait longer.
const DEFAULT_SERVE_CONNECT_TIMEOUT_S: f64 = 3600.0;

pub async fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run_spawned(args).await,
        Command::Serve(args) => serve(args).await,
        Command::Train(args) => train(args).await,
        Command::Eval(args) => eval(args).await,
        Command::Compare(args) => compare(args).await,
        Command::Calibrate(args) => run_calibrate(args).await,
    }
}

struct Resolved {
    config: ConfigFile,
    model: Model,
    controller: ControllerEntry,
}

fn resolve(common: &Common) -> Result<Resolved> {
    let mut config = match &common.config {
        Some(path) => load_config(path)?,
        None => ConfigFile::default(),
    };
    let model_path = common
        .model
        .clone()
        .or_else(|| config.model.clone())
        .unwrap_or_else(|| config::project_root().join(config::DEFAULT_MODEL));
    let model = load_model(&model_path)?;
    if let Some(seconds) = common.first_message_timeout {
        config.timeouts.first_message_s = Some(seconds);
    }
    let controller = match common.controller.as_deref() {
        Some("rule-based") => ControllerEntry::RuleBased,
        Some("setback") => {
            let Setback { occupied, unoccupied, occupied_hours: (start, end) } = Setback::office_default();
            ControllerEntry::Setback { occupied, unoccupied, occupied_hours: [start, end] }
        }
        Some("fixed") | None if !common.set.is_empty() => ControllerEntry::Fixed { values: parse_set(&common.set)? },
        Some("fixed") => bail!("--controller fixed needs --set ROLE=VALUE for the actuators to fix"),
        Some("bdq" | "ddqn-hvac" | "agent") => match &common.checkpoint {
            Some(checkpoint) => ControllerEntry::Agent { checkpoint: checkpoint.clone() },
            None => bail!("--controller {} needs --checkpoint DIR", common.controller.as_deref().unwrap_or("")),
        },
        _ => config.controller.clone().unwrap_or(ControllerEntry::RuleBased),
    };
    Ok(Resolved { config, model, controller })
}

fn parse_set(pairs: &[String]) -> Result<BTreeMap<String, f64>> {
    pairs
        .iter()
        .map(|pair| {
            let (role, value) = pair.split_once('=').with_context(|| format!("--set {pair:?}: expected ROLE=VALUE"))?;
            let value: f64 =
                value.trim().parse().with_context(|| format!("--set {pair:?}: {value:?} is not a number"))?;
            Ok((role.trim().to_owned(), value))
        })
        .collect()
}

async fn locate(common: &Common, config: &ConfigFile) -> Result<EnergyPlus> {
    let explicit = common.energyplus.as_deref().or(config.energyplus.path.as_deref());
    let energyplus = EnergyPlus::locate(explicit).await?;
    tracing::info!(binary = %energyplus.binary.display(), version = %energyplus.version, found_by = energyplus.found_by, "found EnergyPlus");
    Ok(energyplus)
}

fn wiring(model: &Model, config: &ConfigFile, version: Option<octopus_cosim::Version>) -> Wiring {
    let schedule_suffix = config
        .energyplus
        .schedule_suffix
        .clone()
        .unwrap_or_else(|| version.map(|v| v.schedule_suffix()).unwrap_or("_xi_dy_").to_owned());
    Wiring { spec: model.session_spec(), schedule_suffix }
}

/// The run period: the one asked for, else the IDF's first `RunPeriod`,
/// placed in [`CALENDAR_YEAR`].
fn run_period(model: &Model, idf: &str, asked: Option<&str>) -> Result<Period> {
    if let Some(asked) = asked {
        return parse_period(asked);
    }
    let objects = octopus_idf::objects(idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
    let period = objects
        .iter()
        .find(|o| o.is("RunPeriod"))
        .with_context(|| format!("{} has no RunPeriod; choose one with --period", model.idf.display()))?;
    let number = |index: usize| -> Result<u32> {
        let field = period
            .field(index)
            .with_context(|| format!("RunPeriod {} lacks field {}", period.name().unwrap_or(""), index + 1))?;
        field.parse().with_context(|| format!("RunPeriod field {field:?} is not a number"))
    };
    parse_period(&format!("{}/{}-{}/{}", number(1)?, number(2)?, number(4)?, number(5)?))
}

/// The model's controllable copy (see `octopus_idf::controllable_copy`).
fn controllable_model(
    model: &Model,
    period: Option<&str>,
    energyplus: Option<&EnergyPlus>,
) -> Result<(String, Period)> {
    let text =
        std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read the IDF {}", model.idf.display()))?;
    let period = run_period(model, &text, period)?;
    let dictionary = match energyplus {
        Some(energyplus) if model.check_variable_names => {
            let csv = energyplus
                .binary
                .canonicalize()
                .ok()
                .and_then(|b| b.parent().map(|d| d.join("SetupOutputVariables.csv")));
            match csv.and_then(|path| std::fs::read_to_string(path).ok()) {
                Some(csv) => Some(
                    octopus_idf::VariableDictionary::from_setup_csv(&csv)
                        .context("cannot read SetupOutputVariables.csv")?,
                ),
                None => {
                    tracing::warn!(
                        "no SetupOutputVariables.csv beside EnergyPlus; sensor variable names are not checked"
                    );
                    None
                }
            }
        }
        _ => None,
    };
    let actuators: Vec<_> = model
        .roles
        .actuators
        .iter()
        .map(|a| octopus_idf::Actuator { role: a.role.name().into(), input: a.input.clone(), initial: a.initial })
        .collect();
    let observed: Vec<_> = model
        .roles
        .sensors
        .iter()
        .map(|s| octopus_idf::Observed { role: s.role.name().into(), key: s.key.clone(), variable: s.variable.clone() })
        .collect();
    let changes = octopus_idf::Changes {
        run_period: Some(octopus_idf::RunPeriod {
            name: period.name.clone(),
            begin: (chrono::Datelike::month(&period.begin), chrono::Datelike::day(&period.begin)),
            end: (chrono::Datelike::month(&period.end), chrono::Datelike::day(&period.end)),
            year: CALENDAR_YEAR,
        }),
        north_axis_deg: model.north_axis_deg,
        shading_every_timestep: slat_needs_timestep_shading(model, &text)?,
    };
    let copy = octopus_idf::controllable_copy(&text, &actuators, &observed, &changes, dictionary.as_ref())
        .with_context(|| format!("cannot make {} controllable", model.idf.display()))?;
    Ok((copy, period))
}

/// Whether the copy must update shading every time step: the controller
/// moves the slats, and with periodic updates EnergyPlus would recompute the
/// daylight through the blind only every few days, at the angle of the day.
fn slat_needs_timestep_shading(model: &Model, text: &str) -> Result<bool> {
    if !model.roles.has(octopus_building::Actuator::SlatAngle) {
        return Ok(false);
    }
    let update = octopus_idf::shading_update(text).with_context(|| format!("cannot read {}", model.idf.display()))?;
    match update {
        octopus_idf::ShadingUpdate::Timestep => Ok(false),
        octopus_idf::ShadingUpdate::Periodic { days, object } => {
            let which = if object { "its ShadowCalculation" } else { "EnergyPlus's default (no ShadowCalculation object)" };
            tracing::warn!(
                "{}: {which} updates shading every {days} days, so daylight through the blind would follow \
                 slat_angle only at those updates; the copy sets ShadowCalculation's update frequency method to \
                 Timestep (about 25 % slower)",
                model.idf.display()
            );
            Ok(true)
        }
    }
}

/// A fixed controller's values are also the warm-up values: EnergyPlus
/// settles the building before the first exchange, and a what-if run should
/// settle at the values it asks about.
fn warm_up_at_fixed_values(model: &mut Model, controller: &ControllerEntry) -> Result<()> {
    if let ControllerEntry::Fixed { values } = controller {
        let actuation = fixed_actuation(values)?;
        for wire in &mut model.roles.actuators {
            if let Some(value) = actuation.get(wire.role) {
                wire.initial = value.clamp(wire.min, wire.max);
            }
        }
    }
    Ok(())
}

/// The policy a controller entry names, with its label for reports.
fn policy(
    entry: &ControllerEntry,
    model: &Model,
    forecast: Option<&HourlyTemperature>,
) -> Result<(Box<dyn Policy>, String)> {
    Ok(match entry {
        ControllerEntry::RuleBased => (Box::new(RuleBased::default()), "rule-based".into()),
        ControllerEntry::Fixed { values } => {
            let label = values.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(",");
            (Box::new(FixedPolicy(fixed_actuation(values)?)), format!("fixed ({label})"))
        }
        ControllerEntry::Setback { occupied, unoccupied, occupied_hours: [start, end] } => {
            let setback =
                Setback { occupied: occupied.clone(), unoccupied: unoccupied.clone(), occupied_hours: (*start, *end) };
            let layout = model.session_spec().layout();
            (Box::new(InWireOrder::new(setback, &model.roles, &layout)?), "setback".into())
        }
        ControllerEntry::Agent { checkpoint } => {
            let (mut policy, kind) = agent::greedy_policy(checkpoint, model)?;
            policy.set_forecast(forecast.cloned());
            (Box::new(policy), format!("{kind} ({})", checkpoint.display()))
        }
    })
}

/// One co-simulation of a building, as `octopus run` does it.
pub struct Simulation {
    pub config: ConfigFile,
    pub model: Model,
    /// A bundled weather name or an EPW path.
    pub weather: String,
    /// This run's variation of the weather file and its seed (training
    /// episodes, held-out evaluation); None runs the file as it is.
    pub weather_variation: Option<(octopus_weather::Variation, u64)>,
    pub period: Option<String>,
    pub dir: PathBuf,
    pub energyplus: Option<PathBuf>,
    pub record: Option<(PathBuf, bool)>,
    pub connect_timeout_s: Option<f64>,
    pub read_timeout_s: Option<f64>,
}

/// What a simulation produced.
pub struct Outcome<P> {
    pub controller: BuildingController<P>,
    pub session: octopus_cosim::SessionSummary,
    pub dir: PathBuf,
    pub weather_label: String,
    pub controller_label: String,
    pub period: Period,
    pub energyplus: EnergyPlus,
}

/// A simulation made ready: EnergyPlus found, the controllable copy written
/// in memory, the run period fixed.
pub struct Prepared {
    pub energyplus: EnergyPlus,
    python: PathBuf,
    copy: String,
    pub period: Period,
    /// The EPW EnergyPlus runs on (a varied copy beside the run folder when
    /// the weather is varied).
    pub weather: PathBuf,
    pub weather_label: String,
    /// The weather file's hourly dry bulb, for the one-hour-ahead state item.
    pub forecast: HourlyTemperature,
    pub model: Model,
    pub config: ConfigFile,
    dir: PathBuf,
    record: Option<(PathBuf, bool)>,
    connect_timeout_s: Option<f64>,
    read_timeout_s: Option<f64>,
}

impl Prepared {
    /// What a building controller needs for this run.
    pub fn setup(&self) -> Result<BuildingSetup> {
        building_setup(&self.model, &self.config, &self.period)
    }
}

/// What a building controller needs of the model, the reward and the period.
fn building_setup(model: &Model, config: &ConfigFile, period: &Period) -> Result<BuildingSetup> {
    Ok(BuildingSetup {
        roles: model.roles.clone(),
        reward: config.reward.build()?,
        design_illuminance_lux: model.design_illuminance_lux,
        start: period.begin.and_hms_opt(0, 0, 0).expect("midnight exists"),
    })
}

/// Finds EnergyPlus and the validator and writes the model's controllable
/// copy (in memory), with `warm_up` as the actuators' warm-up values.
pub async fn prepare(simulation: Simulation, warm_up: Option<&ControllerEntry>) -> Result<Prepared> {
    let Simulation {
        config,
        mut model,
        weather,
        weather_variation,
        period,
        dir,
        energyplus,
        record,
        connect_timeout_s,
        read_timeout_s,
    } = simulation;
    if let Some(controller) = warm_up {
        warm_up_at_fixed_values(&mut model, controller)?;
    }
    let (mut weather, mut weather_label) = config::weather(&weather, &config::project_root());
    let mut epw = octopus_weather::Epw::read(&weather)
        .context("cannot read the weather file (choose one with --weather)")?;
    if let Some((variation, seed)) = weather_variation {
        epw = variation.apply(&epw, seed);
        let varied = dir.with_extension("epw");
        if let Some(parent) = varied.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        epw.write(&varied).context("cannot write the varied weather file")?;
        weather = varied;
        weather_label = format!("{weather_label}, varied (seed {seed})");
    }
    let forecast = HourlyTemperature(epw.dry_bulb());
    let explicit = energyplus.as_deref().or(config.energyplus.path.as_deref());
    let energyplus = EnergyPlus::locate(explicit).await?;
    tracing::info!(binary = %energyplus.binary.display(), version = %energyplus.version, found_by = energyplus.found_by, "found EnergyPlus");
    let python = locate_validator_python().await?;
    let (copy, period) = controllable_model(&model, period.as_deref(), Some(&energyplus))?;
    Ok(Prepared {
        energyplus,
        python,
        copy,
        period,
        weather,
        weather_label,
        forecast,
        model,
        config,
        dir,
        record,
        connect_timeout_s,
        read_timeout_s,
    })
}

/// Spawns EnergyPlus on a prepared simulation and runs `controller` to the
/// end of the run period. The controller stays the caller's, whatever happens.
pub async fn execute<P: Policy>(
    prepared: &Prepared,
    controller: &mut BuildingController<P>,
) -> Result<octopus_cosim::RunReport> {
    let config = &prepared.config;
    let connect = prepared.connect_timeout_s.or(config.timeouts.connect_s).unwrap_or(DEFAULT_CONNECT_TIMEOUT_S);
    let plan = RunPlan {
        idf: ModelInput::Copy(prepared.copy.clone()),
        weather: prepared.weather.clone(),
        dir: prepared.dir.clone(),
        wiring: wiring(&prepared.model, config, Some(prepared.energyplus.version)),
        connect_timeout: seconds(connect, "the connect timeout")?,
        session: session_options(config.timeouts.first_message_s, prepared.read_timeout_s.or(config.timeouts.read_s))?,
        record: prepared.record.clone(),
    };
    octopus_cosim::energyplus::run_energyplus(&prepared.energyplus, &plan, &prepared.python, controller)
        .await
        .with_context(|| format!("run of {} in {}", prepared.model.name, plan.dir.display()))
}

/// Makes the model's controllable copy, spawns EnergyPlus on it and runs the
/// controller to the end of the run period.
pub async fn simulate(simulation: Simulation, controller: ControllerEntry) -> Result<Outcome<Box<dyn Policy>>> {
    let prepared = prepare(simulation, Some(&controller)).await?;
    let (policy, controller_label) = policy(&controller, &prepared.model, Some(&prepared.forecast))?;
    let mut controller = BuildingController::new(prepared.setup()?, policy);
    let report = execute(&prepared, &mut controller).await?;
    Ok(Outcome {
        controller,
        session: report.summary,
        dir: report.dir,
        weather_label: prepared.weather_label,
        controller_label,
        period: prepared.period,
        energyplus: prepared.energyplus,
    })
}

async fn run_spawned(args: RunArgs) -> Result<()> {
    let Resolved { config, model, controller } = resolve(&args.common)?;
    let weather = args.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| "chicago".into());
    let period = args.common.period.clone().or_else(|| config.period.clone());
    let model_name = model.name.clone();
    let outcome = simulate(
        Simulation {
            dir: args.out.clone().unwrap_or_else(|| default_run_dir(&model.name)),
            config,
            model,
            weather,
            weather_variation: None,
            period,
            energyplus: args.common.energyplus.clone(),
            record: args.common.record.clone().map(|path| (path, args.common.record_timestamps)),
            connect_timeout_s: args.common.connect_timeout,
            read_timeout_s: args.common.read_timeout,
        },
        controller,
    )
    .await?;
    let period_label = format!("{} {CALENDAR_YEAR}", outcome.period.name);
    let info = RunInfo {
        model: &model_name,
        weather: &outcome.weather_label,
        period: &period_label,
        controller: &outcome.controller_label,
        mode: "run",
        energyplus: Some(outcome.energyplus.version.to_string()),
        dir: &outcome.dir,
    };
    finish(&info, &outcome.controller, &outcome.session, args.common.json)
}

fn finish<P: Policy>(
    info: &RunInfo<'_>,
    controller: &BuildingController<P>,
    session: &octopus_cosim::SessionSummary,
    json: bool,
) -> Result<()> {
    let summary = controller.summary();
    report::write(info.dir, info, &summary, session, &controller.setup().roles, controller.records())?;
    if json {
        println!("{}", report::summary_json(info, &summary, session));
    } else {
        print!("{}", report::table(info, &summary, session));
    }
    Ok(())
}

/// A word for `sh`, single-quoted.
fn shell_quote(word: &str) -> String {
    format!("'{}'", word.replace('\'', "'\\''"))
}

/// The command `serve` prints: pasted into a shell, it starts EnergyPlus in
/// `dir` on `weather`.
fn serve_command(dir: &Path, weather: &Path) -> String {
    format!(
        "cd {} && . ./energyplus-env.sh && energyplus -w {} -d out in.idf",
        shell_quote(&dir.display().to_string()),
        shell_quote(&weather.display().to_string())
    )
}

async fn serve(args: ServeArgs) -> Result<()> {
    let resolved = resolve(&args.common)?;
    let Resolved { config, model, .. } = &resolved;
    // The version decides the schedule-name suffix; without a findable
    // EnergyPlus the 25.x rule applies (and the config can override it).
    let energyplus = match locate(&args.common, config).await {
        Ok(energyplus) => Some(energyplus),
        Err(error) => {
            tracing::warn!(%error, "EnergyPlus version unknown; assuming 25.x schedule names");
            None
        }
    };
    let python = locate_validator_python().await?;
    let period_choice = args.common.period.clone().or_else(|| config.period.clone());
    let (copy, period) = controllable_model(model, period_choice.as_deref(), energyplus.as_ref())?;
    let (policy, label) = policy(&resolved.controller, model, None)?;
    let mut controller = BuildingController::new(building_setup(model, config, &period)?, policy);
    let wiring = wiring(model, config, energyplus.as_ref().map(|e| e.version));
    let prepared = prepare_dir(&args.workdir, &wiring, &python).await?;
    let dir = prepared.dir.clone();
    let idf = dir.join("in.idf");
    std::fs::write(&idf, copy).with_context(|| format!("cannot write {}", idf.display()))?;
    let choice = args.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| "chicago".into());
    let (weather, _) = config::weather(&choice, &config::project_root());
    ensure!(weather.is_file(), "no weather file {} (choose one with --weather)", weather.display());
    let weather = weather.canonicalize().with_context(|| format!("cannot resolve {}", weather.display()))?;
    let env_file = dir.join("energyplus-env.sh");
    // The java stand-in first, then the EnergyPlus that Octopus found, so that
    // the printed command runs the same EnergyPlus `octopus run` would.
    let mut path = vec![shell_quote(&prepared.bcvtb.bin.display().to_string())];
    if let Some(folder) = energyplus.as_ref().and_then(|e| e.binary.canonicalize().ok()?.parent().map(Path::to_owned)) {
        path.push(shell_quote(&folder.display().to_string()));
    }
    std::fs::write(
        &env_file,
        format!(
            "# Source this before starting EnergyPlus in {dir}\nexport BCVTB_HOME={home}\nexport PATH={path}:\"$PATH\"\n",
            dir = dir.display(),
            home = shell_quote(&prepared.bcvtb.home.display().to_string()),
            path = path.join(":"),
        ),
    )
    .with_context(|| format!("cannot write {}", env_file.display()))?;
    println!("octopus: listening on {} for {}", prepared.address, model.name);
    println!("octopus: port {}", prepared.address.port());
    println!(
        "octopus: start EnergyPlus in {dir}:\n  {command}",
        dir = dir.display(),
        command = serve_command(&dir, &weather),
    );
    let connect = args.common.connect_timeout.or(config.timeouts.connect_s).unwrap_or(DEFAULT_SERVE_CONNECT_TIMEOUT_S);
    let options =
        session_options(config.timeouts.first_message_s, args.common.read_timeout.or(config.timeouts.read_s))?;
    let record = args.common.record.clone().map(|path| (path, args.common.record_timestamps));
    let served = serve_prepared(
        prepared,
        &wiring.spec,
        seconds(connect, "the connect timeout")?,
        &options,
        record,
        &mut controller,
    )
    .await
    .with_context(|| format!("serving {} in {}", model.name, dir.display()))?;
    let period_label = format!("{} {CALENDAR_YEAR}", period.name);
    let info = RunInfo {
        model: &model.name,
        weather: "as EnergyPlus was started",
        period: &period_label,
        controller: &label,
        mode: "serve",
        energyplus: energyplus.map(|e| e.version.to_string()),
        dir: &dir,
    };
    finish(&info, &controller, &served.summary, args.common.json)
}

fn load_config_and_model(config: Option<&Path>, model: Option<&Path>) -> Result<(ConfigFile, Model)> {
    let config = match config {
        Some(path) => load_config(path)?,
        None => ConfigFile::default(),
    };
    let model_path = model
        .map(Path::to_owned)
        .or_else(|| config.model.clone())
        .unwrap_or_else(|| config::project_root().join(config::DEFAULT_MODEL));
    let model = load_model(&model_path)?;
    Ok((config, model))
}

async fn train(args: TrainArgs) -> Result<()> {
    let (config, model) = load_config_and_model(args.config.as_deref(), args.model.as_deref())?;
    let (out, resume) = match (&args.out, &args.resume) {
        (Some(out), None) => (out.clone(), false),
        (None, Some(dir)) => (dir.clone(), true),
        _ => bail!("give --out DIR for a new run or --resume DIR to continue one"),
    };
    let kind = agent::Kind::parse(&args.agent)?;
    let started = std::time::Instant::now();
    let trained = agent::train(agent::TrainRequest {
        kind,
        config,
        model,
        episodes: args.episodes,
        out: out.clone(),
        resume,
        progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
    })
    .await?;
    println!(
        "octopus train: {} episodes of {} ({} steps, {} learner steps) in {:.1} s; checkpoint in {}, episodes in {}",
        trained.episodes,
        kind.name(),
        trained.env_steps,
        trained.learn_steps,
        started.elapsed().as_secs_f64(),
        out.join("checkpoint").display(),
        out.join("episodes.csv").display()
    );
    Ok(())
}

/// A scenario with its defaults filled in.
struct ScenarioChoice {
    config: ConfigFile,
    model: Model,
    weather: String,
    weather_variation: Option<(octopus_weather::Variation, u64)>,
    period: Option<String>,
}

fn scenario(scenario: &Scenario) -> Result<ScenarioChoice> {
    let (config, model) = load_config_and_model(scenario.config.as_deref(), scenario.model.as_deref())?;
    let weather = scenario.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| "chicago".into());
    let period = scenario.period.clone().or_else(|| config.period.clone());
    let weather_variation = match scenario.weather_seed {
        None => None,
        Some(seed) => {
            if seed < agent::HELD_OUT_SEEDS_FROM {
                tracing::warn!(
                    seed,
                    "weather seeds below {} are training seeds: an agent may have trained on this weather",
                    agent::HELD_OUT_SEEDS_FROM
                );
            }
            let variation = config.training.weather_variation.variation()?.with_context(|| {
                "--weather-seed: [training.weather_variation] varies nothing (sigma, mu and solar_spread are 0)"
            })?;
            Some((variation, seed))
        }
    };
    Ok(ScenarioChoice { config, model, weather, weather_variation, period })
}

async fn eval(args: EvalArgs) -> Result<()> {
    let ScenarioChoice { config, model, weather, weather_variation, period } = scenario(&args.scenario)?;
    let model_name = model.name.clone();
    let outcome = simulate(
        Simulation {
            dir: args.scenario.out.clone().unwrap_or_else(|| default_run_dir(&format!("{model_name}-eval"))),
            config,
            model,
            weather,
            weather_variation,
            period,
            energyplus: None,
            record: None,
            connect_timeout_s: None,
            read_timeout_s: None,
        },
        ControllerEntry::Agent { checkpoint: args.checkpoint.clone() },
    )
    .await?;
    let period_label = format!("{} {CALENDAR_YEAR}", outcome.period.name);
    let info = RunInfo {
        model: &model_name,
        weather: &outcome.weather_label,
        period: &period_label,
        controller: &outcome.controller_label,
        mode: "eval",
        energyplus: Some(outcome.energyplus.version.to_string()),
        dir: &outcome.dir,
    };
    finish(&info, &outcome.controller, &outcome.session, args.json)
}

async fn compare(args: CompareArgs) -> Result<()> {
    let ScenarioChoice { config, model, weather, weather_variation, period } = scenario(&args.scenario)?;
    let mut agents = Vec::new();
    if let Some(ddqn) = &args.ddqn {
        agents.push(("ddqn-hvac", ddqn.clone()));
    }
    if let Some(bdq) = &args.bdq {
        agents.push(("bdq", bdq.clone()));
    }
    ensure!(!agents.is_empty(), "compare needs --bdq DIR and/or --ddqn DIR");
    let out = args.scenario.out.clone().unwrap_or_else(|| default_run_dir(&format!("{}-compare", model.name)));
    let rows = agent::compare(&config, &model, &weather, weather_variation, period.as_deref(), &agents, &out).await?;
    print!("{}", agent::comparison_table(&rows));
    println!("runs in {}", out.display());
    Ok(())
}

async fn run_calibrate(args: CalibrateArgs) -> Result<()> {
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map(usize::from).unwrap_or(1));
    let started = std::time::Instant::now();
    let calibrated = calibrate::calibrate(calibrate::CalibrateRequest {
        file: args.file.clone(),
        out: args.out.clone(),
        jobs,
        progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
    })
    .await?;
    print!("{}", calibrated.markdown.lines().take(7).collect::<Vec<_>>().join("\n") + "\n");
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

fn default_run_dir(model: &str) -> PathBuf {
    let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
    PathBuf::from("runs").join(format!("{model}-{}-{}", now.as_secs(), std::process::id()))
}
