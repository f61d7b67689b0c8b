//! The TOML files at the edge, turned into the runtime types of the library
//! crates. Relative paths in a file are relative to that file's folder.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, ensure, Context, Result};
pub use octopus_building::Rules;
use octopus_building::{Actuation, Actuator, ComfortRanges, RewardConfig};
use octopus_cosim::SessionOptions;
use serde::{Deserialize, Serialize};

mod model;
mod period;
mod training;
mod weather;

pub use model::*;
pub use period::*;
pub use training::*;
pub use weather::*;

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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum FallbackChoice {
    #[default]
    RuleBased,
    None,
}

/// How EnergyPlus runs and what answers a failed step, as the command line
/// chose (`--transport`, `--pin`, `--fallback`); None leaves the file's.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExchangeChoices {
    pub transport: Option<TransportChoice>,
    pub pin: Option<PinChoice>,
    pub fallback: Option<FallbackChoice>,
}

impl ConfigFile {
    /// The command line's choices of transport, pinning and fallback over
    /// the file's, with `transport` where neither chose one.
    pub fn choose(&mut self, exchange: ExchangeChoices, transport: TransportChoice) {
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
    pub fn checkpoint_mut(&mut self) -> Option<&mut PathBuf> {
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum TransportChoice {
    Auto,
    Api,
    Bcvtb,
}

/// `[energyplus] pin`, `--pin`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum PinChoice {
    #[default]
    Auto,
    On,
    Off,
}

impl EnergyPlusEntry {
    /// The command line's choices over the file's, and `default` where neither chose.
    pub fn choose(&mut self, exchange: ExchangeChoices, default: TransportChoice) {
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
    let model_path = match model {
        Some(named) => resolve_model(named)?,
        None => config.model.clone().unwrap_or_else(|| project_root().join(DEFAULT_MODEL)),
    };
    let model = load_model(&model_path)?;
    Ok((config, model))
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

#[cfg(test)]
mod tests {
    use super::*;
    use octopus_building::{Actuator, Sensor, WindowLockout};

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
