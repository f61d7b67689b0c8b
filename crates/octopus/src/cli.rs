//! The command line: what each command takes. Parsed here, turned into the
//! library crates' plain types by the command modules.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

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
    /// Play a recorded session's EnergyPlus lines to a controller, without
    /// EnergyPlus: exit 0 when every answer equals the recorded one.
    Replay(ReplayArgs),
    /// Train an agent (bdq or ddqn-hvac) against EnergyPlus, episode after episode.
    Train(TrainArgs),
    /// Run a trained agent greedily and print the same table as `run`.
    Eval(EvalArgs),
    /// Run rule-based and trained agents on the same weather and period, side by side.
    Compare(CompareArgs),
    /// Calibrate a model: run a grid of parameter values and rank them against a target.
    Calibrate(CalibrateArgs),
    /// Write a trained agent's greedy network as TorchScript, for Python
    /// (`torch.jit.load`): state in, each branch's advantages out.
    Export(ExportArgs),
    /// Make an ensemble of trained agents: OUT/ensemble.toml naming them,
    /// once they are found trained alike; OUT then runs wherever one
    /// agent's checkpoint folder does, on the members' mean Q-values.
    Ensemble(EnsembleArgs),
    /// Write the results README and figures from training runs and comparisons.
    Report(ReportArgs),
    /// List the bundled models (`--model NAME` runs one): zones, what is
    /// actuated, default weather.
    Models(ModelsArgs),
    /// Rank a run's snapshots by the pre-registered rule (comfort limits
    /// first, then energy against the rule-based baseline) from their greedy
    /// rows on the validation weather: the ranking CSV, best first.
    Select(SelectArgs),
}

#[derive(Debug, Args)]
pub struct SelectArgs {
    /// The snapshots' greedy rows on the validation weather
    /// (run,episodes,period,energy_kwh,pmv_violation,illuminance_violation,co2_violation).
    pub table: std::path::PathBuf,
    /// The rule-based baseline's January energy and the PMV violation
    /// limit there, on the validation weather: `KWH,LIMIT`.
    #[arg(long)]
    pub january: octopus_results::select::MonthLimits,
    /// The same for July.
    #[arg(long)]
    pub july: octopus_results::select::MonthLimits,
    /// The rows of the snapshots also measured on a second validation weather.
    #[arg(long, requires_all = ["second_january", "second_july"])]
    pub second: Option<std::path::PathBuf>,
    #[arg(long)]
    pub second_january: Option<octopus_results::select::MonthLimits>,
    #[arg(long)]
    pub second_july: Option<octopus_results::select::MonthLimits>,
}

#[derive(Debug, Args)]
pub struct ModelsArgs {
    /// One JSON array instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The data folder (`results/data`: training/, selection/,
    /// comparisons/, seeds.csv), which `scripts/experiments.sh report`
    /// exports from the run folders.
    #[arg(required_unless_present = "daily")]
    pub data: Option<PathBuf>,
    /// The README's template: Markdown with `{{block}}` placeholders for
    /// the generated tables (`seeds-table`, `main-table`, `selection`, …).
    #[arg(long, required_unless_present = "daily")]
    pub template: Option<PathBuf>,
    /// Where README.md and the PNG figures go.
    #[arg(long, required_unless_present = "daily")]
    pub out: Option<PathBuf>,
    /// Instead: print the `daily.csv` of a comparison folder (each
    /// controller's energy per calendar day, from its `steps.csv`), as the
    /// data folder holds it for the main cases.
    #[arg(long, value_name = "COMPARISON", conflicts_with_all = ["data", "template", "out", "update"])]
    pub daily: Option<PathBuf>,
    /// Another document whose `<!-- report: BLOCK -->` … `<!-- /report -->`
    /// regions get the same blocks (repeatable).
    #[arg(long)]
    pub update: Vec<PathBuf>,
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
    #[command(flatten)]
    pub exchange: ExchangeArgs,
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
    /// The agent's seed, over the configuration's `[agent] seed`: one
    /// configuration for every seed of a study.
    #[arg(long, value_name = "N")]
    pub seed: Option<u32>,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub exchange: ExchangeArgs,
}

/// How EnergyPlus runs and where, and what answers when the controller fails.
#[derive(Debug, Args, Default, Clone)]
pub struct ExchangeArgs {
    /// api: EnergyPlus through libenergyplusapi, in a worker process; bcvtb: a
    /// spawned energyplus over the BCVTB socket; auto: the API where the
    /// EnergyPlus found has it. Default bcvtb for run, auto elsewhere.
    #[arg(long, value_enum)]
    pub transport: Option<octopus_env::config::TransportChoice>,
    /// Pin the exchange to CPUs (one shared by both ends, a learner off it;
    /// or, for a run alone through the API, one each): auto (where a quick
    /// probe finds crossing CPUs slow), on, off.
    #[arg(long, value_enum)]
    pub pin: Option<octopus_env::config::PinChoice>,
    /// What answers a step the controller fails (an error, a non-finite
    /// action, a panic): rule-based (default; logged once and counted as
    /// fallback_steps) or none (the failure ends the run).
    #[arg(long, value_enum)]
    pub fallback: Option<octopus_env::config::FallbackChoice>,
}

impl ExchangeArgs {
    /// What these flags chose, for the configuration to take over its own.
    pub fn choices(&self) -> octopus_env::config::ExchangeChoices {
        octopus_env::config::ExchangeChoices { transport: self.transport, pin: self.pin, fallback: self.fallback }
    }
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
    #[command(flatten)]
    pub exchange: ExchangeArgs,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A checkpoint folder written by `octopus train`.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Hand this branch of the agent (hvac, lighting, blind, window) to the
    /// rule book: its choice is dropped every step, and its actuators do
    /// what DDQN-HVAC's do (lights on the office schedule, blind and window
    /// closed), under the agent's rules. Repeat for several. What one
    /// branch costs or saves, without training again.
    #[arg(long = "rule-branch", value_name = "BRANCH")]
    pub rule_branches: Vec<String>,
    #[command(flatten)]
    pub scenario: Scenario,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// A checkpoint folder written by `octopus train`.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// The TorchScript file to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct EnsembleArgs {
    /// The folder to write `ensemble.toml` into (made if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// The members: checkpoint folders, trained alike (kind, building,
    /// state, actions and the rules around them).
    #[arg(required = true, num_args = 1..)]
    pub members: Vec<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The BDQ checkpoint. With neither agent, compare runs the baselines
    /// alone (rule-based, and setback where the building fits it).
    #[arg(long)]
    pub bdq: Option<PathBuf>,
    /// The DDQN-HVAC checkpoint.
    #[arg(long)]
    pub ddqn: Option<PathBuf>,
    #[command(flatten)]
    pub scenario: Scenario,
    /// Print one JSON object as the last line: per controller the keys of
    /// `run --json`, and BDQ's saved_vs_rule_based, saved_vs_setback and
    /// saved_vs_ddqn_hvac fractions.
    #[arg(long)]
    pub json: bool,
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
    /// Controller: rule-based (default), fixed (with --set), setback (the
    /// rule-based baseline with a night and weekend setback; the two-setpoint
    /// wire-level setback for a model without roles), or bdq / ddqn-hvac /
    /// agent (with --checkpoint).
    #[arg(long, value_parser = ["rule-based", "fixed", "setback", "bdq", "ddqn-hvac", "agent"])]
    pub controller: Option<String>,
    /// A trained agent's checkpoint folder, for --controller bdq.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// A fixed actuator value, ROLE=VALUE (heating_setpoint=21.5); repeat for more.
    #[arg(long = "set", value_name = "ROLE=VALUE")]
    pub set: Vec<String>,
    /// Keep the controller's window closed below this outdoor temperature
    /// (°C) and whenever outdoors is not cooler than the room; with
    /// `--set window_opening=F`, a natural-ventilation rule.
    #[arg(long, value_name = "CELSIUS")]
    pub window_lockout: Option<f64>,
    /// With --window-lockout, also keep the window closed while the room is
    /// less than this many K above the heating setpoint in effect.
    #[arg(long, value_name = "KELVIN", requires = "window_lockout")]
    pub window_lockout_margin: Option<f64>,
    /// With --window-lockout, the window contact: while the window is open
    /// the heating setpoint drops to this (°C).
    #[arg(long, value_name = "CELSIUS", requires = "window_lockout")]
    pub window_contact: Option<f64>,
    /// With --window-lockout, the heating season's lockout: also keep the
    /// window closed while the last 24 hours' mean outdoor temperature is
    /// under this (°C).
    #[arg(long, value_name = "CELSIUS", requires = "window_lockout")]
    pub window_lockout_season: Option<f64>,
    /// Cap the controller's heating setpoint at this (°C) outside the HVAC
    /// hours of the setback baseline (weekdays 5:00 to 18:00): the heating
    /// setback with an optimum start that energy codes require.
    #[arg(long, value_name = "CELSIUS")]
    pub heating_setback: Option<f64>,
    /// Dim the controller's lights within office hours to what keeps this
    /// many lux at the desk with the daylight last measured there.
    #[arg(long, value_name = "LUX")]
    pub daylight_dimming: Option<f64>,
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
    /// Keep EnergyPlus's own output files (eplusout.eso, .eio, .rdd, tabular
    /// reports...); without it EnergyPlus writes only eplusout.err.
    #[arg(long)]
    pub energyplus_output: bool,
    #[command(flatten)]
    pub exchange: ExchangeArgs,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub common: Common,
    /// Weather: chicago (default), merced (Travis AFB, the stand-in for the paper's Merced), tucson (hotter and drier), stockholm, or an EPW file.
    #[arg(long)]
    pub weather: Option<String>,
    /// The run's output folder (new or empty); default runs/<model>-<time>.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A trace recorded by `run --record` (or `serve --record`).
    pub trace: PathBuf,
    /// The same arguments as `run`'s. A trace says what recorded it (model,
    /// weather, period, controller, settings) and replays so without them:
    /// `--config` replaces those settings, and each other flag overrides
    /// its part. A trace from before there was a context needs the flags
    /// it was run with.
    #[command(flatten)]
    pub common: Common,
    /// The weather the recording ran on (for the one-hour-ahead state item).
    #[arg(long)]
    pub weather: Option<String>,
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
