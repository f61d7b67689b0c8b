//! The `octopus` command: parses its arguments and configuration, then hands
//! plain runtime types to the library crates.

pub mod config;

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use octopus_cosim::energyplus::{locate_validator_python, prepare_dir, serve_prepared};
use octopus_cosim::{EnergyPlus, RunPlan, SessionSummary, Wiring};

use crate::config::{load_config, load_model, seconds, session_options, ConfigFile, ControllerEntry};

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
}

/// What both modes share: the building, the controller, the limits.
#[derive(Debug, Args)]
pub struct Common {
    /// A run configuration (TOML); command-line flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The model description (TOML naming the IDF and its exchanged variables).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Controller: `setback` (default) or `fixed` (with --values).
    #[arg(long, value_parser = ["setback", "fixed"])]
    pub controller: Option<String>,
    /// Values for the fixed controller, one per input, comma-separated.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub values: Option<Vec<f64>>,
    /// The EnergyPlus binary (else $ENERGYPLUS, the project venv, PATH).
    #[arg(long)]
    pub energyplus: Option<PathBuf>,
    /// Seconds to wait for EnergyPlus to connect.
    #[arg(long)]
    pub connect_timeout: Option<f64>,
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
    /// The weather file (EPW).
    #[arg(long)]
    pub weather: Option<PathBuf>,
    /// The run's output folder (new or empty); default runs/<model>-<time>.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub common: Common,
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
    }
}

struct Resolved {
    config: ConfigFile,
    model: config::Model,
    controller: ControllerEntry,
}

fn resolve(common: &Common) -> Result<Resolved> {
    let config = match &common.config {
        Some(path) => load_config(path)?,
        None => ConfigFile::default(),
    };
    let model_path =
        common.model.clone().or_else(|| config.model.clone()).unwrap_or_else(|| config::DEFAULT_MODEL.into());
    let model = load_model(&model_path)?;
    let controller = match (common.controller.as_deref(), &common.values) {
        (Some("fixed"), Some(values)) | (None, Some(values)) => ControllerEntry::Fixed { values: values.clone() },
        (Some("fixed"), None) => {
            anyhow::bail!("--controller fixed needs --values (one per input: {})", input_names(&model))
        }
        (Some("setback"), _) => ControllerEntry::default_setback(),
        _ => config.controller.clone().unwrap_or_else(ControllerEntry::default_setback),
    };
    Ok(Resolved { config, model, controller })
}

fn input_names(model: &config::Model) -> String {
    model.spec.inputs.iter().map(|i| i.schedule.as_str()).collect::<Vec<_>>().join(", ")
}

async fn locate(common: &Common, config: &ConfigFile) -> Result<EnergyPlus> {
    let explicit = common.energyplus.as_deref().or(config.energyplus.path.as_deref());
    let energyplus = EnergyPlus::locate(explicit).await?;
    tracing::info!(binary = %energyplus.binary.display(), version = %energyplus.version, found_by = energyplus.found_by, "found EnergyPlus");
    Ok(energyplus)
}

fn wiring(model: &config::Model, config: &ConfigFile, version: Option<octopus_cosim::Version>) -> Wiring {
    let schedule_suffix = config
        .energyplus
        .schedule_suffix
        .clone()
        .unwrap_or_else(|| version.map(|v| v.schedule_suffix()).unwrap_or("_xi_dy_").to_owned());
    Wiring { spec: model.spec.clone(), schedule_suffix }
}

async fn run_spawned(args: RunArgs) -> Result<()> {
    let Resolved { config, model, controller } = resolve(&args.common)?;
    let weather =
        args.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| config::DEFAULT_WEATHER.into());
    let energyplus = locate(&args.common, &config).await?;
    let python = locate_validator_python().await?;
    let dir = args.out.clone().unwrap_or_else(|| default_run_dir(&model.name));
    let connect = args.common.connect_timeout.or(config.timeouts.connect_s).unwrap_or(DEFAULT_CONNECT_TIMEOUT_S);
    let plan = RunPlan {
        idf: model.idf.clone(),
        weather,
        dir,
        wiring: wiring(&model, &config, Some(energyplus.version)),
        connect_timeout: seconds(connect, "the connect timeout")?,
        session: session_options(config.timeouts.first_message_s, args.common.read_timeout.or(config.timeouts.read_s))?,
        record: args.common.record.clone().map(|path| (path, args.common.record_timestamps)),
    };
    let mut controller = controller.build()?;
    let report = octopus_cosim::energyplus::run_energyplus(&energyplus, &plan, &python, &mut *controller)
        .await
        .with_context(|| format!("run of {} in {}", model.name, plan.dir.display()))?;
    let summary = Summary {
        model: &model.name,
        mode: "run",
        energyplus: Some(energyplus.version.to_string()),
        dir: &report.dir,
        session: &report.summary,
        energyplus_wall: Some(report.wall),
        warnings: Some(report.warnings),
    };
    summary.write(&report.dir)?;
    summary.print(args.common.json);
    Ok(())
}

async fn serve(args: ServeArgs) -> Result<()> {
    let Resolved { config, model, controller } = resolve(&args.common)?;
    // The version decides the schedule-name suffix; without a findable
    // EnergyPlus the 25.x rule applies (and the config can override it).
    let version = match locate(&args.common, &config).await {
        Ok(energyplus) => Some(energyplus.version),
        Err(error) => {
            tracing::warn!(%error, "EnergyPlus version unknown; assuming 25.x schedule names");
            None
        }
    };
    let python = locate_validator_python().await?;
    let wiring = wiring(&model, &config, version);
    let prepared = prepare_dir(&args.workdir, &wiring, &python).await?;
    let connect = args.common.connect_timeout.or(config.timeouts.connect_s).unwrap_or(DEFAULT_SERVE_CONNECT_TIMEOUT_S);
    let dir = prepared.dir.clone();
    let env_file = dir.join("energyplus-env.sh");
    std::fs::write(
        &env_file,
        format!(
            "# Source this before starting EnergyPlus in {dir}\nexport BCVTB_HOME='{home}'\nexport PATH='{bin}':\"$PATH\"\n",
            dir = dir.display(),
            home = prepared.bcvtb.home.display(),
            bin = prepared.bcvtb.bin.display()
        ),
    )
    .with_context(|| format!("cannot write {}", env_file.display()))?;
    println!("octopus: listening on {} for {}", prepared.address, model.name);
    println!("octopus: port {}", prepared.address.port());
    println!(
        "octopus: start EnergyPlus in {dir}:\n  cd '{dir}' && . ./energyplus-env.sh && energyplus -w WEATHER.epw -d out '{idf}'",
        dir = dir.display(),
        idf = model.idf.canonicalize().unwrap_or(model.idf.clone()).display()
    );
    let options =
        session_options(config.timeouts.first_message_s, args.common.read_timeout.or(config.timeouts.read_s))?;
    let mut controller = controller.build()?;
    let record = args.common.record.clone().map(|path| (path, args.common.record_timestamps));
    let started = std::time::Instant::now();
    let served = serve_prepared(
        prepared,
        &wiring.spec,
        seconds(connect, "the connect timeout")?,
        &options,
        record,
        &mut *controller,
    )
    .await
    .with_context(|| format!("serving {} in {}", model.name, dir.display()))?;
    let summary = Summary {
        model: &model.name,
        mode: "serve",
        energyplus: version.map(|v| v.to_string()),
        dir: &dir,
        session: &served.summary,
        energyplus_wall: Some(started.elapsed()),
        warnings: None,
    };
    summary.write(&dir)?;
    summary.print(args.common.json);
    Ok(())
}

fn default_run_dir(model: &str) -> PathBuf {
    let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
    PathBuf::from("runs").join(format!("{model}-{}-{}", now.as_secs(), std::process::id()))
}

/// The end-of-run summary, printed and written as `summary.json`.
struct Summary<'a> {
    model: &'a str,
    mode: &'static str,
    energyplus: Option<String>,
    dir: &'a Path,
    session: &'a SessionSummary,
    energyplus_wall: Option<Duration>,
    warnings: Option<usize>,
}

impl Summary<'_> {
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "model": self.model,
            "mode": self.mode,
            "energyplus_version": self.energyplus,
            "dir": self.dir,
            "exchanges": self.session.exchanges,
            "steps": self.session.steps,
            "simulated_days": self.session.last_time / 86400.0,
            "clamped": self.session.clamped,
            "session_wall_s": self.session.wall.as_secs_f64(),
            "energyplus_wall_s": self.energyplus_wall.map(|d| d.as_secs_f64()),
            "energyplus_warnings": self.warnings,
        })
    }

    fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join("summary.json");
        std::fs::write(&path, serde_json::to_string_pretty(&self.json())? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))
    }

    fn print(&self, json: bool) {
        if json {
            println!("{}", self.json());
        } else {
            println!("octopus {}: {}: {} (output in {})", self.mode, self.model, self.session, self.dir.display());
        }
    }
}
