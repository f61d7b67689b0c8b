//! Model descriptions (a model's TOML): its IDF, the roles of its
//! actuators and sensors, and what its metrics read.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context, Result};
use octopus_bcvtb::config::OutputVariable;
use octopus_building::{Actuator, ActuatorWire, ComfortBands, Input, KpiSite, RoleMap, Sensor, SensorWire, Tariff};
use octopus_cosim::{InputSpec, SessionSpec};
use serde::Deserialize;
use sha2::Digest as _;

/// The bundled default building, relative to the checkout.
pub const DEFAULT_MODEL: &str = "energyplus_models/octopus_office/octopus_office.toml";

/// The weather of a run whose model, configuration and command line name none.
pub const DEFAULT_WEATHER: &str = "chicago";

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
    sensors: BTreeMap<String, SensorEntries>,
    /// Check sensor variable names against EnergyPlus's list (default true).
    check_variable_names: Option<bool>,
    /// The weather a run of this model takes unless told otherwise: a
    /// bundled name or an EPW path (default chicago).
    weather: Option<String>,
    /// The floor area the per-m² KPIs divide by (default: the IDF's floor
    /// surfaces, [`octopus_idf::floor_area_m2`]).
    floor_area_m2: Option<f64>,
    /// The comfort bands of the KPIs (default BOPTEST's).
    comfort: Option<ComfortBands>,
    /// The price and emission factor of a kWh (default BOPTEST's constants).
    tariff: Option<TariffEntry>,
}

/// `[tariff]`: constant values, or a schedule file of one row per hour of
/// the day (`hour,price_per_kwh,emission_kg_per_kwh`, 0 to 23).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TariffEntry {
    price_per_kwh: Option<f64>,
    emission_kg_per_kwh: Option<f64>,
    schedule: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActuatorEntry {
    /// The schedule it drives...
    schedule: Option<String>,
    /// ...or the schedules that all take its one value (a thermostat
    /// schedule per zone, shared by one action)...
    schedules: Option<Vec<String>>,
    /// ...or the `ExternalInterface:Variable` (EMS variable).
    variable: Option<String>,
    min: f64,
    max: f64,
    initial: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntry {
    /// The object it reads...
    key: Option<String>,
    /// ...or, for an energy role, the objects whose sum it reads (a coil
    /// per unit, a lights object per zone).
    keys: Option<Vec<String>>,
    variable: String,
}

/// A role's objects: one entry, or, for an energy role whose objects
/// report different variables (a building's gas furnaces and electric
/// reheat coils), a list of entries whose objects are summed together.
#[derive(Debug)]
enum SensorEntries {
    One(SensorEntry),
    Several(Vec<SensorEntry>),
}

/// A table is one entry, an array several: read by what the TOML holds,
/// so that a misspelt field is named as for any other table (an untagged
/// enum would only say that neither form fits).
impl<'de> Deserialize<'de> for SensorEntries {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Entries;
        impl<'de> serde::de::Visitor<'de> for Entries {
            type Value = SensorEntries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table { key or keys, variable }, or an array of such tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<SensorEntries, A::Error> {
                SensorEntry::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(SensorEntries::One)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<SensorEntries, A::Error> {
                Vec::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(SensorEntries::Several)
            }
        }
        deserializer.deserialize_any(Entries)
    }
}

impl SensorEntries {
    fn entries(&self) -> &[SensorEntry] {
        match self {
            SensorEntries::One(entry) => std::slice::from_ref(entry),
            SensorEntries::Several(entries) => entries,
        }
    }
}

/// A loaded model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    /// The file the description names (an IDF, or an epJSON model).
    pub input: PathBuf,
    /// The IDF that runs: `input`, or the IDF an epJSON `input` converts to.
    pub idf: PathBuf,
    pub roles: RoleMap,
    pub north_axis_deg: Option<f64>,
    pub design_illuminance_lux: f64,
    pub check_variable_names: bool,
    /// The weather runs of it take unless told otherwise (`weather` in its
    /// description): a bundled name, or an EPW path relative to it.
    pub default_weather: String,
    /// What the KPIs measure against: comfort bands, tariff, floor area.
    pub kpi_site: KpiSite,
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
        let inputs = match (&entry.schedule, &entry.schedules, &entry.variable) {
            (Some(schedule), None, None) => vec![Input::Schedule(schedule.clone())],
            (None, Some(schedules), None) if !schedules.is_empty() => {
                schedules.iter().map(|schedule| Input::Schedule(schedule.clone())).collect()
            }
            (None, None, Some(variable)) => vec![Input::Variable(variable.clone())],
            _ => bail!(
                "{}: actuator {name} needs exactly one of `schedule`, `schedules` (a non-empty list) and `variable`",
                path.display()
            ),
        };
        for input in inputs {
            actuators.push(ActuatorWire { role, input, min: entry.min, max: entry.max, initial });
        }
    }
    let mut sensors = Vec::new();
    for (name, entries) in &file.sensors {
        let role = Sensor::from_name(name).with_context(|| {
            format!(
                "{}: unknown sensor role {name:?} (known: {})",
                path.display(),
                Sensor::ALL.map(Sensor::name).join(", ")
            )
        })?;
        ensure!(!entries.entries().is_empty(), "{}: sensor {name} is an empty list", path.display());
        for entry in entries.entries() {
            let keys = match (&entry.key, &entry.keys) {
                (Some(key), None) => std::slice::from_ref(key),
                (None, Some(keys)) if !keys.is_empty() => keys.as_slice(),
                _ => {
                    bail!("{}: sensor {name} needs exactly one of `key` and `keys` (a non-empty list)", path.display())
                }
            };
            for key in keys {
                sensors.push(SensorWire { role, key: key.clone(), variable: entry.variable.clone() });
            }
        }
    }
    ensure!(!sensors.is_empty(), "{}: a model must map at least one sensor", path.display());
    // Wire order is role order, whatever the order of the file.
    actuators.sort_by_key(|a| a.role);
    sensors.sort_by_key(|s| s.role);
    let roles = RoleMap { actuators, sensors };
    roles.validate(&[]).with_context(|| format!("invalid model description {}", path.display()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
    let input = base.join(&file.idf);
    let idf = model_input(&input)?;
    // The IDF is read for its floor areas only where the description does
    // not give the building's, or the mapping reads several zones.
    let objects = if file.floor_area_m2.is_none() || roles.zones().len() > 1 {
        let text = std::fs::read_to_string(&idf).with_context(|| format!("cannot read {}", idf.display()))?;
        octopus_idf::objects(&text).with_context(|| format!("cannot read {}", idf.display()))?
    } else {
        Vec::new()
    };
    let kpi_site = KpiSite {
        zone_areas_m2: zone_areas(&objects, &roles),
        comfort: file.comfort.unwrap_or_default(),
        tariff: tariff(file.tariff.as_ref(), base).with_context(|| format!("{}: [tariff]", path.display()))?,
        floor_area_m2: match file.floor_area_m2 {
            Some(area) => {
                ensure!(
                    area.is_finite() && area > 0.0,
                    "{}: floor_area_m2 must be positive, not {area}",
                    path.display()
                );
                area
            }
            None => octopus_idf::floor_area_m2(&objects).filter(|area| *area > 0.0).with_context(|| {
                format!(
                    "{}: no floor area for the KPIs (give floor_area_m2 in m²): {} has no floor surface given by its \
                     vertices",
                    path.display(),
                    idf.display()
                )
            })?,
        },
    };
    Ok(Model {
        name,
        input,
        idf,
        roles,
        north_axis_deg: file.window_azimuth_deg,
        design_illuminance_lux: file
            .design_illuminance_lux
            .unwrap_or(octopus_building::reward::DEFAULT_DESIGN_ILLUMINANCE_LUX),
        check_variable_names: file.check_variable_names.unwrap_or(true),
        default_weather: file
            .weather
            .map_or_else(|| DEFAULT_WEATHER.to_owned(), |w| super::weather_relative_to(base, &w)),
        kpi_site,
    })
}

/// The tariff `[tariff]` gives, BOPTEST's constants where it gives none.
fn tariff(entry: Option<&TariffEntry>, base: &Path) -> Result<Tariff> {
    let Some(entry) = entry else { return Ok(Tariff::default()) };
    match &entry.schedule {
        None => Ok(Tariff::constant(
            entry.price_per_kwh.unwrap_or(Tariff::BOPTEST_PRICE_PER_KWH),
            entry.emission_kg_per_kwh.unwrap_or(Tariff::BOPTEST_EMISSION_KG_PER_KWH),
        )?),
        Some(schedule) => {
            ensure!(
                entry.price_per_kwh.is_none() && entry.emission_kg_per_kwh.is_none(),
                "give either a schedule or constant values, not both"
            );
            #[derive(Deserialize)]
            #[serde(deny_unknown_fields)]
            struct Hour {
                hour: u32,
                price_per_kwh: f64,
                emission_kg_per_kwh: f64,
            }
            let path = base.join(schedule);
            let rows: Vec<Hour> = csv::Reader::from_path(&path)
                .and_then(|mut reader| reader.deserialize().collect())
                .with_context(|| format!("cannot read the schedule {}", path.display()))?;
            if let Some((i, row)) = rows.iter().enumerate().find(|(i, row)| row.hour as usize != *i) {
                bail!("{}: row {} is hour {}, where hour {i} belongs", path.display(), i + 2, row.hour);
            }
            Ok(Tariff::hourly(rows.iter().map(|row| (row.price_per_kwh, row.emission_kg_per_kwh)).collect())?)
        }
    }
}

/// Each zone's floor area, where the mapping reads several zones and each
/// names a zone of the model (`objects`) with a floor (else the comfort is
/// not area-weighted).
fn zone_areas(objects: &[octopus_idf::Object], roles: &RoleMap) -> Option<Vec<f64>> {
    let zones = roles.zones();
    if zones.len() < 2 {
        return None;
    }
    zones.iter().map(|zone| octopus_idf::zone_floor_area_m2(objects, zone)).collect()
}

/// The IDF a model description's `idf` names: that file, or for an epJSON
/// model (`.epJSON`), the IDF the shipped `ConvertInputFormat` writes for
/// it, so that everything downstream (the mapping's checks, the edits, the
/// copy that runs, over either transport) reads an IDF. The conversion is
/// kept by content in the temporary folder, so it runs once per model
/// version, and uses the EnergyPlus found as `run` finds it by default
/// (`$ENERGYPLUS`, the project venv, `PATH`).
fn model_input(path: &Path) -> Result<PathBuf> {
    let epjson = path.extension().is_some_and(|ext| ext.eq_ignore_ascii_case("epjson"));
    if !epjson {
        return Ok(path.to_owned());
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read the epJSON model {}", path.display()))?;
    let digest = sha2::Sha256::digest(text.as_bytes());
    let hex: String = digest.iter().take(8).map(|byte| format!("{byte:02x}")).collect();
    let folder = std::env::temp_dir().join("octopus-epjson").join(hex);
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
    let converted = folder.join(format!("{stem}.idf"));
    if converted.is_file() {
        return Ok(converted);
    }
    let (binary, _) = octopus_cosim::energyplus::find_binary(None).with_context(|| {
        format!("{} is an epJSON model, which ConvertInputFormat (beside EnergyPlus) converts", path.display())
    })?;
    let idf = octopus_cosim::preprocess::convert_epjson(&binary, &text)
        .with_context(|| format!("cannot convert {}", path.display()))?;
    std::fs::create_dir_all(&folder).with_context(|| format!("cannot create {}", folder.display()))?;
    // Written aside and renamed, so that a process reading it meanwhile
    // never sees half a file.
    let partial = folder.join(format!("{stem}.idf.{}", std::process::id()));
    std::fs::write(&partial, idf).with_context(|| format!("cannot write {}", partial.display()))?;
    std::fs::rename(&partial, &converted).with_context(|| format!("cannot write {}", converted.display()))?;
    Ok(converted)
}

/// The bundled model descriptions, by name (a description's file stem):
/// every `energyplus_models/*/*.toml` that reads as one.
pub fn bundled_models(root: &Path) -> Vec<(String, PathBuf)> {
    let mut found = Vec::new();
    let Ok(folders) = std::fs::read_dir(root.join("energyplus_models")) else { return found };
    for folder in folders.flatten() {
        let Ok(files) = std::fs::read_dir(folder.path()) else { continue };
        for file in files.flatten() {
            let path = file.path();
            let is_toml = path.extension().is_some_and(|ext| ext == "toml");
            let describes_a_model =
                || std::fs::read_to_string(&path).is_ok_and(|text| toml::from_str::<ModelFile>(&text).is_ok());
            if is_toml && describes_a_model() {
                let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                found.push((name, path));
            }
        }
    }
    found.sort();
    found
}

/// The model description `--model` names: a file, or a bundled model by
/// name (`octopus models` lists them); an error lists those otherwise.
pub fn resolve_model(named: &Path) -> Result<PathBuf> {
    if named.is_file() {
        return Ok(named.to_owned());
    }
    let bundled = bundled_models(&super::project_root());
    if let Some((_, path)) = bundled.iter().find(|(name, _)| Path::new(name) == named) {
        return Ok(path.clone());
    }
    let names: Vec<&str> = bundled.iter().map(|(name, _)| name.as_str()).collect();
    bail!("no model description {} and no bundled model of that name (bundled: {})", named.display(), names.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Guards the mapping's forms: one action over several schedules, a
    /// role's entries of different variables summed, and errors that name
    /// the field at fault.
    #[test]
    fn a_mapping_takes_shared_schedules_and_lists_of_entries_and_names_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        let idf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../energyplus_models/test_zone/test_zone.idf");
        let load = |body: &str| {
            let path = dir.path().join("m.toml");
            std::fs::write(&path, format!("idf = {idf:?}\n{body}")).unwrap();
            load_model(&path).map_err(|error| format!("{error:#}"))
        };
        let sensors =
            "[sensors]\nindoor_temperature = { key = \"ZONE ONE\", variable = \"Zone Mean Air Temperature\" }\n";
        let model = load(&format!(
            "[actuators]\nheating_setpoint = {{ schedules = [\"HtgSP\", \"Other\"], min = 10.0, max = 30.0 }}\n{sensors}\
             heating_coil_energy = [{{ key = \"A\", variable = \"V1\" }}, {{ keys = [\"B\", \"C\"], variable = \"V2\" }}]\n"
        ))
        .unwrap();
        let inputs: Vec<_> = model.roles.actuators.iter().map(|a| (a.role, a.input.name(), a.initial)).collect();
        assert_eq!(inputs, [(Actuator::HeatingSetpoint, "HtgSP", 20.0), (Actuator::HeatingSetpoint, "Other", 20.0)]);
        assert_eq!(model.roles.actions().count(), 1);
        let heating: Vec<_> = model
            .roles
            .sensor_indices(Sensor::HeatingCoilEnergy)
            .map(|i| (model.roles.sensors[i].key.as_str(), model.roles.sensors[i].variable.as_str()))
            .collect();
        assert_eq!(heating, [("A", "V1"), ("B", "V2"), ("C", "V2")]);
        let cases = [
            (
                format!("[actuators]\nheating_setpoint = {{ schedules = [], min = 10.0, max = 30.0 }}\n{sensors}"),
                "needs exactly one of `schedule`, `schedules` (a non-empty list) and `variable`",
            ),
            (
                format!("[actuators]\nheating_setpoint = {{ schedules = [\"A\", \"a\"], min = 10.0, max = 30.0 }}\n{sensors}"),
                "actuator heating_setpoint drives \"a\" twice",
            ),
            (
                "[sensors]\nindoor_temperature = { key = \"ZONE ONE\", varible = \"Zone Mean Air Temperature\" }\n".into(),
                "unknown field `varible`, expected one of `key`, `keys`, `variable`",
            ),
            ("[sensors]\nfan_energy = [{ key = \"A\" }]\n".into(), "missing field `variable`"),
            ("[sensors]\nfan_energy = []\n".into(), "sensor fan_energy is an empty list"),
            ("[sensors]\nfan_energy = 3\n".into(), "a table { key or keys, variable }, or an array of such tables"),
        ];
        for (body, expected) in cases {
            let error = load(&body).unwrap_err();
            assert!(error.contains(expected), "{body}: {error}");
        }
    }
}
