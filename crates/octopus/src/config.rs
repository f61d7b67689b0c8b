//! The TOML files at the edge, turned into the runtime types of the library
//! crates. Relative paths in a file are relative to that file's folder.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, ensure, Context, Result};
use octopus_bcvtb::config::OutputVariable;
use octopus_control::{Controller, Fixed, Setback};
use octopus_cosim::{InputSpec, SessionOptions, SessionSpec};
use serde::Deserialize;

/// The bundled default building, relative to the checkout.
pub const DEFAULT_MODEL: &str = "energyplus_models/test_zone/test_zone.toml";
/// The bundled default weather: Chicago O'Hare TMY3.
pub const DEFAULT_WEATHER: &str = "weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw";

/// A model description: the IDF and what it exchanges, in wire order.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    idf: PathBuf,
    #[serde(default)]
    inputs: Vec<InputEntry>,
    #[serde(default)]
    outputs: Vec<OutputEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InputEntry {
    schedule: String,
    min: f64,
    max: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputEntry {
    key: String,
    variable: String,
}

/// A loaded model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub idf: PathBuf,
    pub spec: SessionSpec,
}

pub fn load_model(path: &Path) -> Result<Model> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read model description {} (choose one with --model)", path.display()))?;
    let file: ModelFile =
        toml::from_str(&text).with_context(|| format!("invalid model description {}", path.display()))?;
    ensure!(!file.outputs.is_empty(), "{}: a model must list at least one output", path.display());
    for input in &file.inputs {
        ensure!(
            input.min.is_finite() && input.max.is_finite() && input.min <= input.max,
            "{}: input {} has an invalid range [{}, {}]",
            path.display(),
            input.schedule,
            input.min,
            input.max
        );
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
    Ok(Model {
        name,
        idf: base.join(file.idf),
        spec: SessionSpec {
            inputs: file
                .inputs
                .into_iter()
                .map(|i| InputSpec { schedule: i.schedule, min: i.min, max: i.max })
                .collect(),
            outputs: file.outputs.into_iter().map(|o| OutputVariable { key: o.key, name: o.variable }).collect(),
        },
    })
}

/// The run configuration file (`--config`); every field is optional and the
/// command line overrides it.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    pub model: Option<PathBuf>,
    pub weather: Option<PathBuf>,
    pub controller: Option<ControllerEntry>,
    #[serde(default)]
    pub timeouts: TimeoutsEntry,
    #[serde(default)]
    pub energyplus: EnergyPlusEntry,
}

/// `[controller]`: which policy drives the inputs.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ControllerEntry {
    /// The same values every step.
    Fixed { values: Vec<f64> },
    /// Occupied values during `occupied_hours` of each day, unoccupied ones outside.
    Setback { occupied: Vec<f64>, unoccupied: Vec<f64>, occupied_hours: [f64; 2] },
}

impl ControllerEntry {
    /// [`Setback::office_default`].
    pub fn default_setback() -> ControllerEntry {
        let Setback { occupied, unoccupied, occupied_hours: (start, end) } = Setback::office_default();
        ControllerEntry::Setback { occupied, unoccupied, occupied_hours: [start, end] }
    }

    pub fn build(&self) -> Result<Box<dyn Controller>> {
        Ok(match self.clone() {
            ControllerEntry::Fixed { values } => Box::new(Fixed::new(values)),
            ControllerEntry::Setback { occupied, unoccupied, occupied_hours: [start, end] } => {
                if !(0.0..=24.0).contains(&start) || !(0.0..=24.0).contains(&end) || start > end {
                    bail!("setback occupied_hours must be within [0, 24] and in order, not [{start}, {end}]");
                }
                Box::new(Setback { occupied, unoccupied, occupied_hours: (start, end) })
            }
        })
    }
}

/// `[timeouts]`, in seconds.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeoutsEntry {
    pub connect_s: Option<f64>,
    pub first_message_s: Option<f64>,
    pub read_s: Option<f64>,
}

/// `[energyplus]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyPlusEntry {
    /// The EnergyPlus binary (else `$ENERGYPLUS`, the venv, `PATH`).
    pub path: Option<PathBuf>,
    /// Overrides the per-version suffix of schedule names in variables.cfg.
    pub schedule_suffix: Option<String>,
}

pub fn load_config(path: &Path) -> Result<ConfigFile> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read config {}", path.display()))?;
    let mut config: ConfigFile = toml::from_str(&text).with_context(|| format!("invalid config {}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    for path in [&mut config.model, &mut config.weather, &mut config.energyplus.path].into_iter().flatten() {
        *path = base.join(&*path);
    }
    Ok(config)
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

    #[test]
    fn the_bundled_model_loads_with_its_wire_order() {
        let model = load_model(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(DEFAULT_MODEL)).unwrap();
        assert_eq!(model.spec.inputs.iter().map(|i| i.schedule.as_str()).collect::<Vec<_>>(), ["HtgSP", "ClgSP"]);
        assert_eq!(model.spec.outputs.len(), 4);
        assert!(model.idf.ends_with("test_zone.idf"));
    }

    #[test]
    fn a_misspelt_key_is_an_error_that_names_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.toml");
        std::fs::write(&path, "idf = \"x.idf\"\n[[outputs]]\nkey = \"A\"\nvariabel = \"B\"\n").unwrap();
        let error = format!("{:#}", load_model(&path).unwrap_err());
        assert!(error.contains("variabel"), "{error}");
    }

    #[test]
    fn controller_entries_parse_by_kind() {
        let config: ConfigFile = toml::from_str("[controller]\nkind = \"fixed\"\nvalues = [20.0, 25.0]\n").unwrap();
        assert!(matches!(config.controller, Some(ControllerEntry::Fixed { ref values }) if values == &[20.0, 25.0]));
        assert!(toml::from_str::<ConfigFile>("[controller]\nkind = \"magic\"\n").is_err());
    }
}
