//! The output variable names EnergyPlus knows, from the
//! `SetupOutputVariables.csv` that ships beside the binary.

use std::collections::HashSet;

/// Output variable names: literal ones, and patterns in which `{}` stands
/// for a part EnergyPlus fills in at run time ("{} Air Relative Humidity").
#[derive(Debug, Clone, Default)]
pub struct VariableDictionary {
    literal: HashSet<String>,
    patterns: Vec<Vec<String>>,
    all: Vec<String>,
}

impl VariableDictionary {
    /// Reads EnergyPlus's `SetupOutputVariables.csv` (its "Variable name"
    /// column holds `"""Name"""` or `format("... {} ...", ...)`). Rows whose
    /// names are built in code some other way are skipped.
    pub fn from_setup_csv(text: &str) -> Result<VariableDictionary, csv::Error> {
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let column = reader.headers()?.iter().position(|h| h == "Variable name").unwrap_or(1);
        let mut names = Vec::new();
        for record in reader.records() {
            let record = record?;
            let Some(cell) = record.get(column) else { continue };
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
            names.push(name);
        }
        Ok(VariableDictionary::from_names(names))
    }

    pub fn from_names<S: Into<String>>(names: impl IntoIterator<Item = S>) -> VariableDictionary {
        let mut dictionary = VariableDictionary::default();
        for name in names {
            let name: String = name.into();
            if name.contains("{}") {
                dictionary.patterns.push(name.to_ascii_lowercase().split("{}").map(str::to_owned).collect());
            } else {
                dictionary.literal.insert(name.to_ascii_lowercase());
            }
            dictionary.all.push(name);
        }
        dictionary
    }

    /// Whether EnergyPlus reports a variable of this name (case-insensitive,
    /// as EnergyPlus matches them).
    pub fn knows(&self, name: &str) -> bool {
        let name = name.to_ascii_lowercase();
        self.literal.contains(&name) || self.patterns.iter().any(|pattern| matches(pattern, &name))
    }

    /// Up to three known names like `name`, best first.
    pub fn closest(&self, name: &str) -> Vec<String> {
        super::closest(name, self.all.iter().map(String::as_str))
    }
}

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
    fn patterns_with_several_holes_match_in_order() {
        let dictionary = VariableDictionary::from_names(["{} Coil {} Energy"]);
        assert!(dictionary.knows("Heating Coil Electricity Energy"));
        assert!(!dictionary.knows("Coil Electricity Energy"));
        assert!(!dictionary.knows("Heating Coil Energy"));
    }
}
