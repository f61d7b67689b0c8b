//! The output variable names EnergyPlus knows, from the
//! `SetupOutputVariables.csv` that ships beside the binary.

use std::collections::{HashMap, HashSet};

use crate::Object;

/// Output variable names: literal ones, and patterns in which `{}` stands
/// for a part EnergyPlus fills in at run time ("{} Air Relative Humidity").
#[derive(Debug, Clone, Default)]
pub struct VariableDictionary {
    literal: HashMap<String, Vec<Reporting>>,
    patterns: Vec<(Vec<String>, Option<Reporting>)>,
    all: Vec<String>,
}

/// How EnergyPlus's output processor keeps a variable between reports:
/// what an ExternalInterface exchange sends for it is the value kept over
/// the zone time step, which a reader of the live value (the API) has to
/// rebuild from the system time steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Reporting {
    /// Updated every system (HVAC) time step, not once per zone time step.
    pub system_step: bool,
    /// Summed over the zone time step (energies), not averaged.
    pub summed: bool,
}

/// Why a variable's [`Reporting`] is not known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReportingError {
    #[error("EnergyPlus has no output variable {0:?}")]
    Unknown(String),
    #[error("EnergyPlus sets up {0:?} in more than one way (system and zone time step, or summed and averaged)")]
    Ambiguous(String),
}

impl VariableDictionary {
    /// Reads EnergyPlus's `SetupOutputVariables.csv` (its "Variable name"
    /// column holds `"""Name"""` or `format("... {} ...", ...)`). Rows whose
    /// names are built in code some other way are skipped.
    pub fn from_setup_csv(text: &str) -> Result<VariableDictionary, csv::Error> {
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let headers = reader.headers()?.clone();
        let column_of = |name: &str| headers.iter().position(|h| h == name);
        let column = column_of("Variable name").unwrap_or(1);
        let (step_column, store_column) = (column_of("Index type key"), column_of("Variable type key"));
        let mut names = Vec::new();
        for record in reader.records() {
            let record = record?;
            let Some(cell) = record.get(column) else { continue };
            let step = step_column.and_then(|c| record.get(c));
            let store = store_column.and_then(|c| record.get(c));
            let reporting = match (step, store) {
                (Some(step), Some(store)) if step.ends_with("::System") || step.ends_with("::Zone") => {
                    Some(Reporting { system_step: step.ends_with("::System"), summed: store.ends_with("::Sum") })
                }
                _ => None,
            };
            let name = if let Some(quoted) = cell.strip_prefix('"').and_then(|c| c.strip_suffix('"')) {
                quoted.to_owned()
            } else if let Some(format) = cell.strip_prefix("format(\"") {
                match format.split_once('"') {
                    Some((pattern, _)) => pattern.to_owned(),
                    None => continue,
                }
            } else {
                continue;
            };
            names.push((name, reporting));
        }
        Ok(VariableDictionary::with_reporting(names))
    }

    pub fn from_names<S: Into<String>>(names: impl IntoIterator<Item = S>) -> VariableDictionary {
        VariableDictionary::with_reporting(names.into_iter().map(|name| (name, None)))
    }

    /// Names with how each is reported, where known.
    pub fn with_reporting<S: Into<String>>(
        names: impl IntoIterator<Item = (S, Option<Reporting>)>,
    ) -> VariableDictionary {
        let mut dictionary = VariableDictionary::default();
        for (name, reporting) in names {
            let name: String = name.into();
            if name.contains("{}") {
                let parts = name.to_ascii_lowercase().split("{}").map(str::to_owned).collect();
                dictionary.patterns.push((parts, reporting));
            } else {
                let kinds = dictionary.literal.entry(name.to_ascii_lowercase()).or_default();
                kinds.extend(reporting.filter(|r| !kinds.contains(r)));
            }
            dictionary.all.push(name);
        }
        dictionary
    }

    /// Whether EnergyPlus reports a variable of this name (case-insensitive,
    /// as EnergyPlus matches them).
    pub fn knows(&self, name: &str) -> bool {
        let name = name.to_ascii_lowercase();
        self.literal.contains_key(&name) || self.patterns.iter().any(|(pattern, _)| matches(pattern, &name))
    }

    /// How EnergyPlus keeps the variable `name`: a literal name's own rows
    /// decide, else the most specific patterns it fills (the most fixed
    /// text: "{} Mean Air Temperature" over "{} Air Temperature"); they
    /// must agree.
    pub fn reporting(&self, name: &str) -> Result<Reporting, ReportingError> {
        let lower = name.to_ascii_lowercase();
        let kinds: HashSet<Reporting> = match self.literal.get(&lower) {
            Some(kinds) => kinds.iter().copied().collect(),
            None => {
                let filled: Vec<(usize, Reporting)> = self
                    .patterns
                    .iter()
                    .filter(|(pattern, _)| matches(pattern, &lower))
                    .filter_map(|(pattern, reporting)| Some((pattern.iter().map(String::len).sum(), (*reporting)?)))
                    .collect();
                let most = filled.iter().map(|(fixed, _)| *fixed).max().unwrap_or(0);
                filled.into_iter().filter(|(fixed, _)| *fixed == most).map(|(_, kind)| kind).collect()
            }
        };
        let mut kinds = kinds.into_iter();
        match (kinds.next(), kinds.next()) {
            (Some(kind), None) => Ok(kind),
            (None, _) => Err(ReportingError::Unknown(name.to_owned())),
            (Some(_), Some(_)) => Err(ReportingError::Ambiguous(name.to_owned())),
        }
    }

    /// How EnergyPlus keeps the variable `name` of the object `key` among
    /// `objects`. Where the name alone is [`ReportingError::Ambiguous`]
    /// because two modules set it up at different steps ("Baseboard
    /// Electricity Energy": an HVAC baseboard's, every system step; an
    /// internal-gains baseboard's, every zone step), the key's class
    /// decides: a zone or an internal gain reports every zone step, any
    /// other object (HVAC equipment) every system step.
    pub fn reporting_of(&self, name: &str, key: &str, objects: &[Object]) -> Result<Reporting, ReportingError> {
        let ambiguous = match self.reporting(name) {
            Err(ReportingError::Ambiguous(ambiguous)) => ambiguous,
            decided => return decided,
        };
        let class = objects.iter().find(|object| object.name().is_some_and(|n| n.eq_ignore_ascii_case(key)));
        let Some(class) = class else { return Err(ReportingError::Ambiguous(ambiguous)) };
        let zone_step = ZONE_STEP_CLASSES.iter().any(|zone_step| class.is(zone_step));
        let kinds: HashSet<Reporting> =
            self.literal.get(&name.to_ascii_lowercase()).into_iter().flatten().copied().collect();
        let mut fitting = kinds.into_iter().filter(|kind| kind.system_step != zone_step);
        match (fitting.next(), fitting.next()) {
            (Some(kind), None) => Ok(kind),
            _ => Err(ReportingError::Ambiguous(ambiguous)),
        }
    }

    /// Up to three known names like `name`, best first.
    pub fn closest(&self, name: &str) -> Vec<String> {
        super::closest(name, self.all.iter().map(String::as_str))
    }
}

/// The classes whose objects' variables EnergyPlus updates once per zone
/// time step: the zone itself and the internal gains (`InternalHeatGains.cc`).
const ZONE_STEP_CLASSES: &[&str] = &[
    "Zone",
    "People",
    "Lights",
    "ElectricEquipment",
    "GasEquipment",
    "HotWaterEquipment",
    "SteamEquipment",
    "OtherEquipment",
    "ElectricEquipment:ITE:AirCooled",
    "ZoneBaseboard:OutdoorTemperatureControlled",
    "ZoneContaminantSourceAndSink:CarbonDioxide",
];

/// Whether `name` is `parts` joined by non-empty fillings.
fn matches(parts: &[String], name: &str) -> bool {
    let (first, rest) = parts.split_first().expect("split always yields one part");
    let Some(mut remaining) = name.strip_prefix(first.as_str()) else { return false };
    for (index, part) in rest.iter().enumerate() {
        let last = index + 1 == rest.len();
        if last {
            return remaining.len() > part.len() && remaining.ends_with(part.as_str());
        }
        // A filling is at least one character long.
        match remaining.get(1..).and_then(|r| r.find(part.as_str())) {
            Some(at) => remaining = &remaining[1 + at + part.len()..],
            None => return false,
        }
    }
    remaining.is_empty()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_literal_and_formatted_names_from_the_setup_csv() {
        let csv = "Filename,Variable name,Units\n\
            A.cc,\"\"\"Zone Mean Air Temperature\"\"\",C\n\
            B.cc,\"format(\"\"Daylighting Reference Point {} Illuminance\"\", refPtNum)\",lux\n\
            C.cc,sOutputVariable,J\n";
        let dictionary = VariableDictionary::from_setup_csv(csv).unwrap();
        let cases = [
            ("Zone Mean Air Temperature", true),
            ("zone mean air temperature", true),
            ("Daylighting Reference Point 1 Illuminance", true),
            ("Daylighting Reference Point Illuminance", false),
            ("Zone Mean Air Temp", false),
        ];
        for (name, known) in cases {
            assert_eq!(dictionary.knows(name), known, "{name}");
        }
    }

    #[test]
    fn knows_how_each_variable_is_kept_between_reports() {
        let csv = "Filename,Variable name,Units,Variable reference,Index type key,Variable type key,Keyed value\n\
            A.cc,\"\"\"Fan Electricity Energy\"\"\",J,x,OutputProcessor::TimeStepType::System,OutputProcessor::StoreType::Sum,k\n\
            B.cc,\"format(\"\"{} Mean Air Temperature\"\", p)\",C,x,OutputProcessor::TimeStepType::Zone,OutputProcessor::StoreType::Average,k\n\
            C.cc,\"\"\"Odd Energy\"\"\",J,x,OutputProcessor::TimeStepType::System,OutputProcessor::StoreType::Sum,k\n\
            D.cc,\"\"\"Odd Energy\"\"\",J,x,OutputProcessor::TimeStepType::Zone,OutputProcessor::StoreType::Sum,k\n\
            E.cc,\"format(\"\"{} Air Temperature\"\", p)\",C,x,OutputProcessor::TimeStepType::System,OutputProcessor::StoreType::Average,k\n";
        let dictionary = VariableDictionary::from_setup_csv(csv).unwrap();
        let kind = |system_step, summed| Ok(Reporting { system_step, summed });
        let cases = [
            ("Fan Electricity Energy", kind(true, true)),
            ("Zone Mean Air Temperature", kind(false, false)),
            ("Zone Air Temperature", kind(true, false)),
            ("Odd Energy", Err(ReportingError::Ambiguous("Odd Energy".into()))),
            ("Fan Energy", Err(ReportingError::Unknown("Fan Energy".into()))),
        ];
        for (name, expected) in cases {
            assert_eq!(dictionary.reporting(name), expected, "{name}");
        }
    }

    /// Guards the small data centre's baseboard over the API: a name two
    /// modules set up at different steps is read as its key's class says.
    #[test]
    fn an_ambiguous_name_is_read_at_the_step_of_its_keys_class() {
        let csv = "Filename,Variable name,Units,Variable reference,Index type key,Variable type key,Keyed value\n\
            BaseboardElectric.cc,\"\"\"Baseboard Electricity Energy\"\"\",J,x,OutputProcessor::TimeStepType::System,OutputProcessor::StoreType::Sum,k\n\
            InternalHeatGains.cc,\"\"\"Baseboard Electricity Energy\"\"\",J,x,OutputProcessor::TimeStepType::Zone,OutputProcessor::StoreType::Sum,k\n";
        let dictionary = VariableDictionary::from_setup_csv(csv).unwrap();
        let objects = crate::objects(
            "ZoneHVAC:Baseboard:Convective:Electric, Room Baseboard, Always On;\n\
             ZoneBaseboard:OutdoorTemperatureControlled, Gains Baseboard, Room;\n",
        )
        .unwrap();
        let name = "Baseboard Electricity Energy";
        let cases = [
            ("Room Baseboard", Ok(Reporting { system_step: true, summed: true })),
            ("gains baseboard", Ok(Reporting { system_step: false, summed: true })),
            ("Nowhere", Err(ReportingError::Ambiguous(name.into()))),
        ];
        for (key, expected) in cases {
            assert_eq!(dictionary.reporting_of(name, key, &objects), expected, "{key}");
        }
        assert_eq!(
            dictionary.reporting_of("Odd", "Room Baseboard", &objects),
            Err(ReportingError::Unknown("Odd".into()))
        );
    }

    #[test]
    fn patterns_with_several_holes_match_in_order() {
        let dictionary = VariableDictionary::from_names(["{} Coil {} Energy"]);
        assert!(dictionary.knows("Heating Coil Electricity Energy"));
        assert!(!dictionary.knows("Coil Electricity Energy"));
        assert!(!dictionary.knows("Heating Coil Energy"));
    }
}
