//! The TOML files at the edge, turned into the runtime types of the library
//! crates. Relative paths in a file are relative to that file's folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, ensure, Context, Result};
use chrono::{Datelike, NaiveDate};
use octopus_bcvtb::config::OutputVariable;
pub use octopus_building::Rules;
use octopus_building::StateItem;
use octopus_building::{
    ActionConfig, Actuation, Actuator, ActuatorWire, Branch, ComfortRanges, Input, RewardConfig, RoleMap, Sensor,
    SensorWire,
};
use octopus_cosim::{InputSpec, SessionOptions, SessionSpec};
use serde::{Deserialize, Serialize};

/// The bundled default building, relative to the checkout.
pub const DEFAULT_MODEL: &str = "energyplus_models/octopus_office/octopus_office.toml";

/// Weather files that ship with the project, by short name.
pub const WEATHER: &[(&str, &str, &str)] = &[
    ("chicago", "weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw", "Chicago O'Hare TMY3"),
    (
        "tucson",
        "weather/USA_AZ_Davis-Monthan.AFB.722745_TMY3.epw",
        "Tucson Davis-Monthan AFB TMY3 (hot-dry, warmer than the paper's Merced)",
    ),
    (
        "merced",
        "weather/USA_CA_Travis.AFB.745160_TMY3.epw",
        "Travis AFB TMY3, Fairfield CA (stand-in for the paper's Merced)",
    ),
];

/// The calendar year of every run period: it fixes each date's weekday.
pub const CALENDAR_YEAR: i32 = 2017;

/// A model description (`energyplus_models/*/*.toml`, or a user's mapping).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    idf: PathBuf,
    /// Azimuth of the model's +y axis (Building's North Axis), degrees.
    window_azimuth_deg: Option<f64>,
    design_illuminance_lux: Option<f64>,
    #[serde(default)]
    actuators: BTreeMap<String, ActuatorEntry>,
    #[serde(default)]
    sensors: BTreeMap<String, SensorEntry>,
    /// Check sensor variable names against EnergyPlus's list (default true).
    check_variable_names: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActuatorEntry {
    /// The schedule it drives...
    schedule: Option<String>,
    /// ...or the `ExternalInterface:Variable` (EMS variable).
    variable: Option<String>,
    min: f64,
    max: f64,
    initial: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntry {
    key: String,
    variable: String,
}

/// A loaded model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub idf: PathBuf,
    pub roles: RoleMap,
    pub north_axis_deg: Option<f64>,
    pub design_illuminance_lux: f64,
    pub check_variable_names: bool,
}

impl Model {
    /// The session's wire layout: actuators and sensors in role order.
    pub fn session_spec(&self) -> SessionSpec {
        SessionSpec {
            inputs: self
                .roles
                .actuators
                .iter()
                .map(|a| InputSpec { input: a.input.clone(), min: a.min, max: a.max })
                .collect(),
            outputs: self
                .roles
                .sensors
                .iter()
                .map(|s| OutputVariable { key: s.key.clone(), name: s.variable.clone() })
                .collect(),
        }
    }
}

pub fn load_model(path: &Path) -> Result<Model> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read model description {} (choose one with --model)", path.display()))?;
    let file: ModelFile =
        toml::from_str(&text).with_context(|| format!("invalid model description {}", path.display()))?;
    let mut actuators = Vec::new();
    for (name, entry) in &file.actuators {
        let role = Actuator::from_name(name).with_context(|| {
            format!(
                "{}: unknown actuator role {name:?} (known: {})",
                path.display(),
                Actuator::ALL.map(Actuator::name).join(", ")
            )
        })?;
        ensure!(
            entry.min.is_finite() && entry.max.is_finite() && entry.min <= entry.max,
            "{}: actuator {name} has an invalid range [{}, {}]",
            path.display(),
            entry.min,
            entry.max
        );
        let initial = entry.initial.unwrap_or((entry.min + entry.max) / 2.0);
        let input = match (&entry.schedule, &entry.variable) {
            (Some(schedule), None) => Input::Schedule(schedule.clone()),
            (None, Some(variable)) => Input::Variable(variable.clone()),
            _ => bail!("{}: actuator {name} needs exactly one of `schedule` and `variable`", path.display()),
        };
        actuators.push(ActuatorWire { role, input, min: entry.min, max: entry.max, initial });
    }
    let mut sensors = Vec::new();
    for (name, entry) in &file.sensors {
        let role = Sensor::from_name(name).with_context(|| {
            format!(
                "{}: unknown sensor role {name:?} (known: {})",
                path.display(),
                Sensor::ALL.map(Sensor::name).join(", ")
            )
        })?;
        sensors.push(SensorWire { role, key: entry.key.clone(), variable: entry.variable.clone() });
    }
    ensure!(!sensors.is_empty(), "{}: a model must map at least one sensor", path.display());
    // Wire order is role order, whatever the order of the file.
    actuators.sort_by_key(|a| a.role);
    sensors.sort_by_key(|s| s.role);
    let roles = RoleMap { actuators, sensors };
    roles.validate(&[]).with_context(|| format!("invalid model description {}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
    Ok(Model {
        name,
        idf: base.join(file.idf),
        roles,
        north_axis_deg: file.window_azimuth_deg,
        design_illuminance_lux: file
            .design_illuminance_lux
            .unwrap_or(octopus_building::reward::DEFAULT_DESIGN_ILLUMINANCE_LUX),
        check_variable_names: file.check_variable_names.unwrap_or(true),
    })
}

/// The run configuration file (`--config`); every field is optional and the
/// command line overrides it.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    pub model: Option<PathBuf>,
    pub weather: Option<String>,
    pub period: Option<String>,
    pub controller: Option<ControllerEntry>,
    #[serde(default)]
    pub reward: RewardEntry,
    #[serde(default)]
    pub timeouts: TimeoutsEntry,
    #[serde(default)]
    pub energyplus: EnergyPlusEntry,
    /// `[agent]`: the agents' hyperparameters, kept as a table here: they
    /// are `octopus_bdq::Hyperparameters`, which `octopus-agents` reads
    /// (this crate links no libtorch).
    pub agent: Option<toml::Table>,
    #[serde(default)]
    pub training: TrainingEntry,
    /// What answers a step the controller fails: `rule-based` (default) or
    /// `none` (the failure ends the run).
    pub fallback: Option<FallbackChoice>,
}

/// `fallback`, `--fallback`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum FallbackChoice {
    #[default]
    RuleBased,
    None,
}

impl ConfigFile {
    /// The command line's choices of transport, pinning and fallback over
    /// the file's, with `transport` where neither chose one.
    pub fn choose(&mut self, exchange: &crate::cli::ExchangeArgs, transport: TransportChoice) {
        self.energyplus.choose(exchange, transport);
        self.fallback = exchange.fallback.or(self.fallback);
    }

    /// `controller`, with the fallback this configuration asks for.
    pub fn with_fallback<P: octopus_building::Policy>(
        &self,
        controller: octopus_building::BuildingController<P>,
    ) -> octopus_building::BuildingController<P> {
        match self.fallback.unwrap_or_default() {
            FallbackChoice::RuleBased => controller,
            FallbackChoice::None => controller.without_fallback(),
        }
    }
}

/// `[controller]`: which policy drives the building.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ControllerEntry {
    /// The paper's rule-based baseline.
    RuleBased,
    /// The same values every step, by actuator role; roles left out keep
    /// their initial values.
    Fixed { values: BTreeMap<String, f64> },
    /// The rule-based baseline with a night and weekend setback; the
    /// defaults are `octopus_building::RuleBasedSetback`'s (72/74 °F on
    /// weekdays 5:00–18:00, 62/85 °F otherwise).
    RuleBasedSetback {
        /// Heating and cooling setpoints while the HVAC is on, °F (the
        /// rule-based baseline's 70/74 unless given).
        #[serde(default)]
        occupied_f: Option<[f64; 2]>,
        /// Heating and cooling setpoints while the HVAC is off, °F.
        #[serde(default)]
        unoccupied_f: Option<[f64; 2]>,
        /// Weekday hours the HVAC runs at the occupied setpoints.
        #[serde(default)]
        hvac_hours: Option<[f64; 2]>,
    },
    /// Wire-level night setback: one value per input, in wire order.
    Setback { occupied: Vec<f64>, unoccupied: Vec<f64>, occupied_hours: [f64; 2] },
    /// A trained agent (BDQ or DDQN-HVAC), acting greedily; the branches in
    /// `rule_branches` are handed to the rule book (`eval --rule-branch`).
    Agent {
        checkpoint: PathBuf,
        #[serde(default)]
        rule_branches: Vec<String>,
    },
    /// Another controller with some actuators held at fixed values, by
    /// role, whatever it chooses (`--set` beside `--controller`).
    Holding { values: BTreeMap<String, f64>, controller: Box<ControllerEntry> },
    /// Another controller whose window stays closed below `min_outdoor_c`
    /// outdoors and whenever outdoors is not cooler than the room, and with
    /// `heating_margin_k` while the room is less than that above the heating
    /// setpoint (`--window-lockout`, `--window-lockout-margin`); with
    /// `contact_heating_c` the heating setpoint drops to that while the
    /// window is open (`--window-contact`); with `prevailing_min_c` it stays
    /// closed while the last 24 hours' mean outdoor temperature is under
    /// that, the heating season (`--window-lockout-season`).
    WindowLockout {
        min_outdoor_c: f64,
        #[serde(default)]
        heating_margin_k: Option<f64>,
        #[serde(default)]
        contact_heating_c: Option<f64>,
        #[serde(default)]
        prevailing_min_c: Option<f64>,
        controller: Box<ControllerEntry>,
    },
    /// Another controller whose lights, within office hours, keep
    /// `target_lux` at the desk with the daylight last measured there
    /// (`--daylight-dimming`).
    DaylightDimming { target_lux: f64, controller: Box<ControllerEntry> },
    /// Another controller whose heating setpoint is at most `cap_c` outside
    /// the setback baseline's HVAC hours (`--heating-setback`).
    HeatingSetback { cap_c: f64, controller: Box<ControllerEntry> },
}

impl ControllerEntry {
    /// The rule-based setback with its defaults.
    pub fn rule_based_setback() -> ControllerEntry {
        ControllerEntry::RuleBasedSetback { occupied_f: None, unoccupied_f: None, hvac_hours: None }
    }

    /// The trained agent in `checkpoint`, all its branches its own.
    pub fn agent(checkpoint: PathBuf) -> ControllerEntry {
        ControllerEntry::Agent { checkpoint, rule_branches: Vec::new() }
    }

    /// The controller this one wraps: held values and rules wrap a base
    /// controller; a base wraps none. The one place that knows which
    /// entries wrap, so that every walk over them sees every layer.
    pub fn inner(&self) -> Option<&ControllerEntry> {
        match self {
            ControllerEntry::Holding { controller, .. }
            | ControllerEntry::WindowLockout { controller, .. }
            | ControllerEntry::DaylightDimming { controller, .. }
            | ControllerEntry::HeatingSetback { controller, .. } => Some(controller),
            ControllerEntry::RuleBased
            | ControllerEntry::Fixed { .. }
            | ControllerEntry::RuleBasedSetback { .. }
            | ControllerEntry::Setback { .. }
            | ControllerEntry::Agent { .. } => None,
        }
    }

    fn inner_mut(&mut self) -> Option<&mut ControllerEntry> {
        match self {
            ControllerEntry::Holding { controller, .. }
            | ControllerEntry::WindowLockout { controller, .. }
            | ControllerEntry::DaylightDimming { controller, .. }
            | ControllerEntry::HeatingSetback { controller, .. } => Some(controller),
            _ => None,
        }
    }

    /// This entry and every one it wraps, outermost first, the base last.
    pub fn layers(&self) -> impl Iterator<Item = &ControllerEntry> {
        std::iter::successors(Some(self), |entry| entry.inner())
    }

    /// The trained agent's checkpoint folder, if an agent chooses.
    pub(crate) fn checkpoint_mut(&mut self) -> Option<&mut PathBuf> {
        let mut entry = self;
        loop {
            if let ControllerEntry::Agent { checkpoint, .. } = entry {
                return Some(checkpoint);
            }
            entry = entry.inner_mut()?;
        }
    }

    /// Whether a trained agent chooses (some of) the actions.
    pub fn is_an_agent(&self) -> bool {
        self.layers().any(|entry| matches!(entry, ControllerEntry::Agent { .. }))
    }

    /// The actuator values fixed at any layer (a fixed controller's, or
    /// those held over another), which are also the warm-up's.
    pub fn fixed_values(&self) -> Option<&BTreeMap<String, f64>> {
        self.layers().find_map(|entry| match entry {
            ControllerEntry::Fixed { values } | ControllerEntry::Holding { values, .. } => Some(values),
            _ => None,
        })
    }
}

/// Fixed values by role name, checked.
pub fn fixed_actuation(values: &BTreeMap<String, f64>) -> Result<Actuation> {
    let mut actuation = Actuation::default();
    for (name, &value) in values {
        let role = Actuator::from_name(name).with_context(|| {
            format!(
                "fixed controller: unknown actuator {name:?} (known: {})",
                Actuator::ALL.map(Actuator::name).join(", ")
            )
        })?;
        ensure!(value.is_finite(), "fixed controller: {name} = {value} is not a finite number");
        actuation.set(role, value);
    }
    Ok(actuation)
}

/// `[reward]`: the comfort ranges and the reward's weights and scales.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RewardEntry {
    pub weights: Option<[f64; 4]>,
    pub scale: Option<[f64; 4]>,
    /// κ for the thermal, visual and air terms (see `RewardConfig`).
    pub violation_penalty: Option<[f64; 3]>,
    pub pmv: Option<f64>,
    pub illuminance_lux: Option<[f64; 2]>,
    pub co2_ppm: Option<[f64; 2]>,
}

impl RewardEntry {
    pub fn build(&self) -> Result<RewardConfig> {
        let defaults = RewardConfig::default();
        let ranges = ComfortRanges {
            pmv: self.pmv.unwrap_or(defaults.ranges.pmv),
            illuminance_lux: self.illuminance_lux.map(|[a, b]| (a, b)).unwrap_or(defaults.ranges.illuminance_lux),
            co2_ppm: self.co2_ppm.map(|[a, b]| (a, b)).unwrap_or(defaults.ranges.co2_ppm),
        };
        let config = RewardConfig {
            weights: self.weights.unwrap_or(defaults.weights),
            scale: self.scale.unwrap_or(defaults.scale),
            violation_penalty: self.violation_penalty.unwrap_or(defaults.violation_penalty),
            ranges,
        };
        ensure!(config.scale.iter().all(|s| s.is_finite() && *s > 0.0), "[reward] scale must be positive");
        ensure!(config.weights.iter().all(|w| w.is_finite() && *w >= 0.0), "[reward] weights must be non-negative");
        ensure!(
            config.violation_penalty.iter().all(|p| p.is_finite() && *p >= 0.0),
            "[reward] violation_penalty must be non-negative"
        );
        Ok(config)
    }
}

/// `[timeouts]`, in seconds.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeoutsEntry {
    pub connect_s: Option<f64>,
    pub first_message_s: Option<f64>,
    pub read_s: Option<f64>,
}

/// `[energyplus]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyPlusEntry {
    /// The EnergyPlus binary (else `$ENERGYPLUS`, the venv, `PATH`).
    pub path: Option<PathBuf>,
    /// Overrides the per-version suffix of schedule names in variables.cfg.
    pub schedule_suffix: Option<String>,
    /// Keep EnergyPlus's own output files (eso, eio, rdd, tabular...);
    /// default off: only eplusout.err, since the values come over the socket.
    pub keep_output: Option<bool>,
    /// How EnergyPlus runs: `bcvtb` (a spawned `energyplus` over the
    /// socket), `api` (through `libenergyplusapi`, in a worker process), or
    /// `auto` (the API where the EnergyPlus found has it). Default: `bcvtb`
    /// for `run` and `serve`, `auto` for the rest.
    pub transport: Option<TransportChoice>,
    /// Keep the exchange (the session and its EnergyPlus) on one CPU, and a
    /// learner off it: `auto` (default: where a probe finds it pays), `on`, `off`.
    pub pin: Option<PinChoice>,
}

/// `[energyplus] transport`, `--transport`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TransportChoice {
    Auto,
    Api,
    Bcvtb,
}

/// `[energyplus] pin`, `--pin`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PinChoice {
    #[default]
    Auto,
    On,
    Off,
}

impl EnergyPlusEntry {
    /// The command line's choices over the file's, and `default` where neither chose.
    pub fn choose(&mut self, exchange: &crate::cli::ExchangeArgs, default: TransportChoice) {
        self.transport = exchange.transport.or(self.transport).or(Some(default));
        self.pin = exchange.pin.or(self.pin);
    }
}

/// A configuration's text, its `[training]` rules read in either form:
/// files written before the rules were one value name them flat beside
/// the other keys of `[training]`, and those keys move into its `rules`
/// table (which reads both forms) before the whole is read.
pub fn parse_config(text: &str) -> Result<ConfigFile> {
    let mut table: toml::Table = toml::from_str(text)?;
    let Some(toml::Value::Table(training)) = table.get_mut("training") else { return Ok(toml::from_str(text)?) };
    let flat: Vec<(String, toml::Value)> = Rules::FLAT_NAMES
        .iter()
        .filter_map(|&name| training.remove(name).map(|value| (name.to_owned(), value)))
        .collect();
    if flat.is_empty() {
        // Read from the text, so that an error shows its line.
        return Ok(toml::from_str(text)?);
    }
    match training.entry("rules").or_insert_with(|| toml::Value::Table(toml::Table::new())) {
        toml::Value::Table(rules) => {
            for (name, value) in flat {
                ensure!(!rules.contains_key(&name), "[training] and [training.rules] both give {name}");
                rules.insert(name, value);
            }
        }
        _ => bail!("[training] rules must be a table"),
    }
    Ok(toml::Value::Table(table).try_into()?)
}

pub fn load_config(path: &Path) -> Result<ConfigFile> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config {}", path.display()))?;
    let mut config = parse_config(&text).with_context(|| format!("invalid config {}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let checkpoint = config.controller.as_mut().and_then(ControllerEntry::checkpoint_mut);
    for path in [&mut config.model, &mut config.energyplus.path, &mut config.training.warm_start]
        .into_iter()
        .flatten()
        .chain(checkpoint)
    {
        *path = base.join(&*path);
    }
    if let Some(weather) = &mut config.weather {
        *weather = weather_relative_to(base, weather);
    }
    Ok(config)
}

pub fn load_config_and_model(config: Option<&Path>, model: Option<&Path>) -> Result<(ConfigFile, Model)> {
    let config = match config {
        Some(path) => load_config(path)?,
        None => ConfigFile::default(),
    };
    let model_path = model
        .map(Path::to_owned)
        .or_else(|| config.model.clone())
        .unwrap_or_else(|| project_root().join(DEFAULT_MODEL));
    let model = load_model(&model_path)?;
    Ok((config, model))
}

/// The state items a `[training] state` list names.
pub fn state_items(names: &[String]) -> Result<Vec<StateItem>> {
    octopus_building::state_items(names).context("[training] state")
}

/// `[training]`: what the episodes run on.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TrainingEntry {
    /// Weather per episode, cycled: bundled names or EPW paths.
    pub weathers: Vec<String>,
    /// Run period per episode, cycled: months or M/D-M/D.
    pub periods: Vec<String>,
    /// Write a checkpoint every this many episodes (and after the last).
    pub checkpoint_every: u64,
    /// Save the replay buffer with each checkpoint, so that a resumed run
    /// learns from the same experience (large: about 1 kB a transition).
    pub save_replay: bool,
    /// Also keep every checkpoint, without the replay buffer, under
    /// `snapshots/episode-NNNN/` (about 1.4 MB each for ours), so that the
    /// agent to ship can be chosen on validation weather among a run's
    /// episodes (early stopping) rather than taken from its last one.
    pub keep_checkpoints: bool,
    /// Earlier steps in the state, besides the current one.
    pub history: usize,
    /// BDQ's branches (the paper's ablation): any of hvac, lighting, blind, window.
    pub branches: Vec<String>,
    /// Levels per branch, in the order hvac, lighting, blind, window, each
    /// spread evenly over the paper's range (15–31.25 °C, dimming 0–1,
    /// 1–180°, opening 0–1). The paper's are 66, 33, 33, 33.
    pub levels: [usize; 4],
    /// The window branch's levels run from the first opening fraction to the
    /// second (the paper's 0–1). In this office an opening past a quarter
    /// costs HVAC energy in every month measured (Merced's July: −10 % at a
    /// quarter, +3 % at a half, +48 % fully open), so `[0.0, 0.25]` keeps the
    /// levels, and their exploration, where opening can pay.
    pub window_range: [f64; 2],
    /// `[training.rules]`: what the agent's choices act under whatever it
    /// asks (`octopus_building::Rules`: the lights' shutoff, the window
    /// lockout and its conditions, the heating setback, the daylight
    /// floor). None by default, as the paper's agent. The flat keys that
    /// files written before held them under (`lights_scheduled_shutoff`,
    /// `window_lockout_c`, …, beside the other keys here) still read.
    pub rules: Rules,
    /// Keep each episode's folder (EnergyPlus's output, about 1.2 MB a
    /// January) under episodes/; by default it is removed once the episode's
    /// row is written.
    pub keep_episode_output: bool,
    /// The learner runs on a thread of its own while EnergyPlus simulates,
    /// and the network that acts catches up with it every this many
    /// transitions (96: a day of 15-minute steps), so that the two cores
    /// work at once instead of taking turns. The updates taken are the same;
    /// the actions come from weights up to two days of updates old, and a
    /// run stays deterministic for its seed. 0: the learner takes the
    /// updates each transition owes before the next action, in turn with
    /// EnergyPlus (how the agents committed before this setting learnt).
    pub learner_sync_steps: usize,
    /// A trained agent's checkpoint to start from instead of random weights
    /// (relative to the configuration file): each weight of the same name and
    /// shape is copied, so a BDQ agent on a DDQN-HVAC checkpoint with the same
    /// state and network sizes starts with its trunk, value head and HVAC
    /// branch. None: start afresh. A resumed run ignores it.
    pub warm_start: Option<PathBuf>,
    /// Keep the trunk and branches the warm start copied fixed, so that the
    /// copied branches act as they did (a BDQ agent on DDQN-HVAC's trunk and
    /// HVAC branch keeps its setpoint policy) and only the value head and
    /// the other branches learn. Needs `warm_start`.
    pub warm_start_frozen: bool,
    /// The state items, by name: the paper's fifteen sensor roles, and any
    /// of occupants, daylight_illuminance, co2, occupied, hour_sin,
    /// hour_cos, weekday, outdoor_temperature_next_hour,
    /// outdoor_minus_indoor_temperature.
    pub state: Vec<String>,
    /// `[training.weather_variation]`: each episode's weather is the file's
    /// with Ornstein–Uhlenbeck noise on the dry bulb, seeded by the episode
    /// number (`weather_seed` in episodes.csv). Set `sigma = 0` to train on
    /// the files as they are.
    pub weather_variation: VariationEntry,
}

/// Training uses weather seeds below this; evaluation on seeds from here on
/// is on weather the agent never saw.
pub const HELD_OUT_SEEDS_FROM: u64 = 1_000_000;

/// `[training.weather_variation]`.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct VariationEntry {
    /// Stationary standard deviation of the added noise, °C.
    pub sigma: f64,
    /// Its mean, °C (a warmer or colder year).
    pub mu: f64,
    /// Its time constant, hours: how long a warm or cold spell lasts.
    pub tau_hours: f64,
    /// Solar radiation scaled by one factor per episode in [1 − s, 1 + s].
    pub solar_spread: f64,
}

impl Default for VariationEntry {
    /// Weather-to-weather spells of a day or so, ±1.5 °C: about the spread
    /// of January means between years in Chicago is larger (several °C),
    /// so this is a modest variation, not a new climate.
    fn default() -> VariationEntry {
        VariationEntry { sigma: 1.5, mu: 0.0, tau_hours: 24.0, solar_spread: 0.0 }
    }
}

impl VariationEntry {
    /// None when it changes nothing.
    pub fn variation(&self) -> Result<Option<octopus_weather::Variation>> {
        ensure!(
            self.sigma >= 0.0 && self.tau_hours > 0.0 && (0.0..1.0).contains(&self.solar_spread) && self.mu.is_finite(),
            "[training.weather_variation] needs sigma >= 0, tau_hours > 0 and 0 <= solar_spread < 1"
        );
        if self.sigma == 0.0 && self.mu == 0.0 && self.solar_spread == 0.0 {
            return Ok(None);
        }
        Ok(Some(octopus_weather::Variation {
            temperature: octopus_weather::OrnsteinUhlenbeck {
                sigma: self.sigma,
                mu: self.mu,
                tau_hours: self.tau_hours,
            },
            solar_spread: self.solar_spread,
        }))
    }
}

impl Default for TrainingEntry {
    fn default() -> TrainingEntry {
        TrainingEntry {
            weathers: vec!["chicago".into()],
            periods: vec!["january".into()],
            checkpoint_every: 5,
            save_replay: false,
            keep_checkpoints: false,
            history: 1,
            branches: vec!["hvac".into(), "lighting".into(), "blind".into(), "window".into()],
            levels: octopus_building::ActionConfig::default().levels(),
            window_range: [0.0, 1.0],
            rules: Rules::none(),
            keep_episode_output: false,
            learner_sync_steps: 96,
            warm_start: None,
            warm_start_frozen: false,
            state: StateItem::paper().into_iter().map(|item| item.name().to_owned()).collect(),
            weather_variation: VariationEntry::default(),
        }
    }
}

/// The checkout whose bundled models and weather the defaults name:
/// `$OCTOPUS_HOME`, else the nearest folder holding `energyplus_models/`
/// above the current directory or the executable, else the current directory.
pub fn project_root() -> PathBuf {
    if let Some(home) = std::env::var_os("OCTOPUS_HOME") {
        return PathBuf::from(home);
    }
    let starts = [std::env::current_dir().ok(), std::env::current_exe().ok()];
    starts
        .into_iter()
        .flatten()
        .find_map(|start| start.ancestors().find(|dir| dir.join("energyplus_models").is_dir()).map(Path::to_owned))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// A weather choice written in a file in `base`: a bundled name stays a
/// name, a path is taken relative to the file.
pub fn weather_relative_to(base: &Path, choice: &str) -> String {
    if WEATHER.iter().any(|(name, _, _)| *name == choice) {
        choice.to_owned()
    } else {
        base.join(choice).to_string_lossy().into_owned()
    }
}

/// A weather choice that names neither a bundled weather nor a file is
/// refused with the names there are.
pub fn check_weather(choice: &str) -> Result<()> {
    let (path, _) = weather(choice, &project_root());
    if !path.is_file() {
        let known: Vec<&str> = WEATHER.iter().map(|(name, ..)| *name).collect();
        bail!("unknown weather {choice:?}: neither a bundled name ({}) nor an EPW file", known.join(", "));
    }
    Ok(())
}

/// A weather choice: a bundled name or a path to an EPW.
pub fn weather(choice: &str, root: &Path) -> (PathBuf, String) {
    match WEATHER.iter().find(|(name, _, _)| *name == choice) {
        Some((_, file, label)) => (root.join(file), (*label).to_owned()),
        None => {
            let path = PathBuf::from(choice);
            let label = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| choice.to_owned());
            (path, label)
        }
    }
}

/// A run period: a month's name (`january`), or `M/D-M/D`.
#[derive(Debug, Clone, PartialEq)]
pub struct Period {
    pub name: String,
    pub begin: NaiveDate,
    pub end: NaiveDate,
}

impl Period {
    pub fn days(&self) -> u64 {
        (self.end - self.begin).num_days() as u64 + 1
    }

    /// The run period as reports name it (`January 2017`).
    pub fn label(&self) -> String {
        format!("{} {CALENDAR_YEAR}", self.name)
    }

    /// Zone steps at four a hour, as the bundled models run.
    pub fn steps(&self) -> u64 {
        self.days() * 96
    }
}

pub fn parse_period(text: &str) -> Result<Period> {
    const MONTHS: [&str; 12] = [
        "january",
        "february",
        "march",
        "april",
        "may",
        "june",
        "july",
        "august",
        "september",
        "october",
        "november",
        "december",
    ];
    let lower = text.to_ascii_lowercase();
    if let Some(index) = MONTHS.iter().position(|m| *m == lower) {
        let month = index as u32 + 1;
        let begin = NaiveDate::from_ymd_opt(CALENDAR_YEAR, month, 1).expect("a month's first day");
        let next = if month == 12 {
            NaiveDate::from_ymd_opt(CALENDAR_YEAR + 1, 1, 1)
        } else {
            NaiveDate::from_ymd_opt(CALENDAR_YEAR, month + 1, 1)
        };
        let end = next.expect("the next month's first day").pred_opt().expect("a day before");
        let mut name = lower.clone();
        name[..1].make_ascii_uppercase();
        return Ok(Period { name, begin, end });
    }
    let parse_day = |day: &str| -> Result<NaiveDate> {
        let (month, day) = day.trim().split_once('/').with_context(|| format!("{day:?} is not M/D"))?;
        NaiveDate::from_ymd_opt(CALENDAR_YEAR, month.parse()?, day.parse()?)
            .with_context(|| format!("{month}/{day} is not a date"))
    };
    let Some((begin, end)) = text.split_once('-') else {
        bail!("run period {text:?}: give a month (january) or M/D-M/D (1/1-1/7)");
    };
    let (begin, end) = (parse_day(begin)?, parse_day(end)?);
    ensure!(begin <= end, "run period {text:?} ends before it begins");
    let whole_month =
        begin.day() == 1 && end.month() == begin.month() && end.succ_opt().is_some_and(|next| next.day() == 1);
    if whole_month {
        return parse_period(MONTHS[begin.month0() as usize]);
    }
    Ok(Period { name: format!("{}-{}", begin.format("%-m/%-d"), end.format("%-m/%-d")), begin, end })
}

pub fn seconds(value: f64, what: &str) -> Result<Duration> {
    Duration::try_from_secs_f64(value)
        .map_err(|_| anyhow::anyhow!("{what} must be a positive number of seconds, not {value}"))
}

/// The session limits from `[timeouts]` and the command line.
pub fn session_options(first_message_s: Option<f64>, read_s: Option<f64>) -> Result<SessionOptions> {
    let mut options = SessionOptions::default();
    if let Some(s) = first_message_s {
        options.first_message_timeout = seconds(s, "the first-message timeout")?;
    }
    if let Some(s) = read_s {
        options.read_timeout = seconds(s, "the read timeout")?;
    }
    Ok(options)
}

/// The action space of `branches` with `levels` per branch (hvac, lighting,
/// blind, window), over the paper's ranges but the window's, which runs
/// over `window_range`.
pub fn action_config(branches: &[String], levels: [usize; 4], window_range: [f64; 2]) -> Result<ActionConfig> {
    ensure!(levels.iter().all(|&n| n >= 2), "[training] levels must be at least 2 per branch, not {levels:?}");
    let [low, high] = window_range;
    ensure!(
        (0.0..high).contains(&low) && high <= 1.0,
        "[training] window_range must be two opening fractions with 0 <= low < high <= 1, not {window_range:?}"
    );
    let mut config = ActionConfig { branches: [false; 4], ..ActionConfig::default() };
    (config.window.low, config.window.high) = (low, high);
    let [hvac, lighting, blind, window] = levels;
    config.hvac.count = hvac;
    config.lighting.count = lighting;
    config.blind.count = blind;
    config.window.count = window;
    for name in branches {
        let named = branch(name)?;
        let index = Branch::ALL.iter().position(|&b| b == named).expect("every branch is in ALL");
        config.branches[index] = true;
    }
    Ok(config)
}

/// The branch called `name` (`hvac`, `lighting`, `blind`, `window`), or an
/// error that names the known ones.
pub fn branch(name: &str) -> Result<Branch> {
    Branch::parse(name).with_context(|| {
        let known: Vec<&str> = Branch::ALL.iter().map(|branch| branch.name()).collect();
        format!("unknown branch {name:?} (known: {})", known.join(", "))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use octopus_building::WindowLockout;

    fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    #[test]
    fn the_bundled_models_load_in_role_order() {
        let office = load_model(&root().join(DEFAULT_MODEL)).unwrap();
        assert_eq!(office.roles.actuators.len(), 5);
        assert_eq!(office.roles.actuators[0].role, Actuator::HeatingSetpoint);
        assert_eq!(office.roles.sensors.len(), 22);
        assert_eq!(office.roles.sensors[0].role, Sensor::OutdoorTemperature);
        let zone = load_model(&root().join("energyplus_models/test_zone/test_zone.toml")).unwrap();
        let spec = zone.session_spec();
        assert_eq!(spec.inputs.iter().map(|i| i.input.name()).collect::<Vec<_>>(), ["HtgSP", "ClgSP"]);
        assert_eq!(spec.outputs[1].name, "Zone Mean Air Temperature");
    }

    #[test]
    fn unknown_roles_and_keys_are_errors_that_name_them() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("idf = \"x.idf\"\n[sensors]\nindoor_temp = { key = \"Z\", variable = \"V\" }\n", "unknown sensor role \"indoor_temp\""),
            ("idf = \"x.idf\"\n[actuators]\nblinds = { schedule = \"S\", min = 0, max = 1 }\n[sensors]\nco2 = { key = \"Z\", variable = \"V\" }\n", "unknown actuator role \"blinds\""),
            ("idf = \"x.idf\"\n[sensors]\nco2 = { key = \"Z\", varible = \"V\" }\n", "varible"),
        ];
        for (text, expected) in cases {
            let path = dir.path().join("m.toml");
            std::fs::write(&path, text).unwrap();
            let error = format!("{:#}", load_model(&path).unwrap_err());
            assert!(error.contains(expected), "{error}");
        }
    }

    #[test]
    fn periods_are_months_or_day_ranges_of_2017() {
        let january = parse_period("january").unwrap();
        assert_eq!((january.begin.to_string(), january.end.to_string()), ("2017-01-01".into(), "2017-01-31".into()));
        assert_eq!(january.name, "January");
        let july = parse_period("July").unwrap();
        assert_eq!(july.end.to_string(), "2017-07-31");
        let week = parse_period("1/9-1/13").unwrap();
        assert_eq!((week.begin.to_string(), week.end.to_string()), ("2017-01-09".into(), "2017-01-13".into()));
        assert_eq!(parse_period("7/1-7/31").unwrap().name, "July");
        assert!(parse_period("2/30-3/1").is_err());
        assert!(parse_period("someday").is_err());
    }

    #[test]
    fn training_rules_read_nested_and_as_the_flat_keys_of_older_files() {
        // The committed main configuration names its rules flat, as written before.
        let merced =
            load_config(&root().join("energyplus_models/octopus_office/experiments/main/ours-merced.toml")).unwrap();
        let lockout = WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: None,
            contact_heating_c: Some(15.0),
            prevailing_min_c: Some(15.0),
        };
        let shipped = Rules::new(true, Some(lockout), Some(16.67), Some(530.0)).unwrap();
        assert_eq!(merced.training.rules, shipped);
        let nested = "[training]\nhistory = 1\n[training.rules]\nlights_shutoff = true\nheating_setback_c = 16.67\n\
                      daylight_floor_lux = 530.0\nwindow = { lockout_c = 15.0, contact_heating_c = 15.0, prevailing_c = 15.0 }\n";
        assert_eq!(parse_config(nested).unwrap().training.rules, shipped);
        assert_eq!(parse_config("[training]\nhistory = 2\n").unwrap().training.rules, Rules::none());
        let cases = [
            (
                "[training]\nheating_setback_c = 16\n[training.rules]\nheating_setback_c = 17\n",
                "[training] and [training.rules] both give heating_setback_c",
            ),
            (
                "[training]\nwindow_lockout_c = 15\n[training.rules]\nwindow = { lockout_c = 15 }\n",
                "window and window_lockout_c name the same rule",
            ),
            (
                "[training]\nwindow_contact_heating_c = 15\n",
                "window_contact_heating_c is a condition of the lockout: set window_lockout_c too",
            ),
            ("[training.rules]\nwindow = { contact_heating_c = 15 }\n", "missing field `lockout_c`"),
            ("[training]\nwindow_lockout = 15\n", "unknown field `window_lockout`"),
        ];
        for (text, expected) in cases {
            let error = format!("{:#}", parse_config(text).unwrap_err());
            assert!(error.contains(expected), "{text}: {error}");
        }
    }

    #[test]
    fn controller_entries_parse_by_kind() {
        let config: ConfigFile =
            toml::from_str("[controller]\nkind = \"fixed\"\nvalues = { heating_setpoint = 20.0, dimming = 0.5 }\n")
                .unwrap();
        let Some(ControllerEntry::Fixed { values }) = config.controller else { panic!() };
        let actuation = fixed_actuation(&values).unwrap();
        assert_eq!(
            (actuation.heating_setpoint, actuation.dimming, actuation.slat_angle),
            (Some(20.0), Some(0.5), None)
        );
        assert!(toml::from_str::<ConfigFile>("[controller]\nkind = \"magic\"\n").is_err());
        let error = fixed_actuation(&BTreeMap::from([("dimmer".to_string(), 1.0)])).unwrap_err().to_string();
        assert!(error.contains("unknown actuator \"dimmer\""), "{error}");
    }

    #[test]
    fn a_locked_daylight_dimmed_agent_s_checkpoint_is_relative_to_the_configuration_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.toml");
        std::fs::write(
            &path,
            "[controller]\nkind = \"daylight-dimming\"\ntarget_lux = 520.0\n\
             [controller.controller]\nkind = \"window-lockout\"\nmin_outdoor_c = 15.0\nheating_margin_k = 1.0\n\
             contact_heating_c = 15.0\nprevailing_min_c = 15.0\ncontroller = { kind = \"agent\", checkpoint = \"agents/bdq\" }\n",
        )
        .unwrap();
        let config = load_config(&path).unwrap();
        let Some(ControllerEntry::DaylightDimming { target_lux: 520.0, controller }) = &config.controller else {
            panic!("{:?}", config.controller)
        };
        let ControllerEntry::WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: Some(1.0),
            contact_heating_c: Some(15.0),
            prevailing_min_c: Some(15.0),
            controller,
        } = &**controller
        else {
            panic!("{controller:?}")
        };
        assert_eq!(**controller, ControllerEntry::agent(dir.path().join("agents/bdq")));
        assert!(config.controller.as_ref().unwrap().is_an_agent());
    }

    #[test]
    fn a_held_agent_s_checkpoint_is_relative_to_the_configuration_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.toml");
        std::fs::write(
            &path,
            "[controller]\nkind = \"holding\"\nvalues = { window_opening = 0.0 }\n\
             controller = { kind = \"agent\", checkpoint = \"agents/bdq\" }\n",
        )
        .unwrap();
        let config = load_config(&path).unwrap();
        let Some(ControllerEntry::Holding { values, controller }) = &config.controller else { panic!() };
        assert_eq!(values, &BTreeMap::from([("window_opening".to_string(), 0.0)]));
        assert_eq!(**controller, ControllerEntry::agent(dir.path().join("agents/bdq")));
        assert!(config.controller.as_ref().unwrap().is_an_agent());
    }
}
