//! `octopus models`: the bundled model descriptions and what each maps,
//! so that a model can be chosen by name (`--model NAME`).

use anyhow::{Context, Result};
use serde::Serialize;

use crate::config::{bundled_models, load_model, project_root};

/// One bundled model, as listed.
#[derive(Debug, Serialize)]
pub struct ModelListing {
    pub name: String,
    /// Its description, relative to the checkout.
    pub description: String,
    /// The model file its description names (an IDF or an epJSON model),
    /// relative to the checkout.
    pub idf: String,
    /// `Zone` objects in its IDF.
    pub zones: usize,
    /// Zone time steps an hour (its `Timestep` object; EnergyPlus's
    /// default, 6, where it has none): one exchange each.
    pub steps_per_hour: u32,
    /// The actuator roles it maps, in wire order.
    pub actuated: Vec<&'static str>,
    /// How many sensor roles it maps.
    pub sensors: usize,
    pub weather: String,
    /// Its Gymnasium id (`octopus_gym` registers it): `octopus/<Name>-v0`.
    pub gym_id: String,
}

/// `octopus/<Name>-v0` for the model `name`: its words in CamelCase, the
/// project's own `octopus_` prefix dropped (`octopus_office`: `Office`).
pub fn gym_id(name: &str) -> String {
    let words = name.strip_prefix("octopus_").unwrap_or(name).split(['_', '-']);
    let camel: String = words
        .map(|word| {
            let mut letters = word.chars();
            letters.next().map(|first| first.to_uppercase().chain(letters).collect::<String>()).unwrap_or_default()
        })
        .collect();
    format!("octopus/{camel}-v0")
}

/// Every bundled model that loads, by name. One that does not is left
/// out with a warning that says why, so that a broken model never hides
/// the others (the Python front lists them when it is imported).
pub fn listings() -> Result<Vec<ModelListing>> {
    let root = project_root();
    let mut listed = Vec::new();
    for (name, path) in bundled_models(&root) {
        match listing(&root, name, &path) {
            Ok(listing) => listed.push(listing),
            Err(error) => tracing::warn!("the bundled model {} is left out: {error:#}", path.display()),
        }
    }
    Ok(listed)
}

fn listing(root: &std::path::Path, name: String, path: &std::path::Path) -> Result<ModelListing> {
    let model = load_model(path)?;
    let idf = std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
    let objects = octopus_idf::objects(&idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
    Ok(ModelListing {
        gym_id: gym_id(&name),
        name,
        description: path.strip_prefix(root).unwrap_or(path).display().to_string(),
        idf: model.input.strip_prefix(root).unwrap_or(&model.input).display().to_string(),
        zones: objects.iter().filter(|object| object.is("Zone")).count(),
        steps_per_hour: match objects.iter().find(|object| object.is("Timestep")).and_then(|object| object.field(0)) {
            Some(field) => {
                field.parse().with_context(|| format!("{}: Timestep {field:?} is not a count", path.display()))?
            }
            None => 6,
        },
        actuated: model.roles.actions().map(|actuator| actuator.role.name()).collect(),
        sensors: model.roles.sensors.len(),
        weather: model.default_weather.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gym_ids_are_the_names_in_camel_case_without_the_projects_prefix() {
        for (name, id) in [
            ("octopus_office", "octopus/Office-v0"),
            ("octopus_office_literal", "octopus/OfficeLiteral-v0"),
            ("test_zone", "octopus/TestZone-v0"),
            ("5zone", "octopus/5zone-v0"),
        ] {
            assert_eq!(gym_id(name), id);
        }
    }
}
