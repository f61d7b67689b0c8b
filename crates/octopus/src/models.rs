//! `octopus models`: the bundled model descriptions and what each maps,
//! so that a model can be chosen by name (`--model NAME`).

use anyhow::{Context, Result};
use serde::Serialize;

use crate::cli::ModelsArgs;
use crate::config::{bundled_models, load_model, project_root};

/// One bundled model, as listed.
#[derive(Debug, Serialize)]
pub struct ModelListing {
    pub name: String,
    /// Its description, relative to the checkout.
    pub description: String,
    /// `Zone` objects in its IDF.
    pub zones: usize,
    /// The actuator roles it maps, in wire order.
    pub actuated: Vec<&'static str>,
    /// How many sensor roles it maps.
    pub sensors: usize,
    pub weather: String,
}

/// Every bundled model, by name.
pub fn listings() -> Result<Vec<ModelListing>> {
    let root = project_root();
    let mut listed = Vec::new();
    for (name, path) in bundled_models(&root) {
        let model = load_model(&path)?;
        let idf =
            std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
        let objects = octopus_idf::objects(&idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
        listed.push(ModelListing {
            name,
            description: path.strip_prefix(&root).unwrap_or(&path).display().to_string(),
            zones: objects.iter().filter(|object| object.is("Zone")).count(),
            actuated: model.roles.actuators.iter().map(|actuator| actuator.role.name()).collect(),
            sensors: model.roles.sensors.len(),
            weather: model.default_weather.clone(),
        });
    }
    Ok(listed)
}

pub fn command(args: ModelsArgs) -> Result<()> {
    let listed = listings()?;
    if args.json {
        println!("{}", serde_json::to_string(&listed)?);
        return Ok(());
    }
    println!("{:<26} {:>5}  {:<9} actuated", "model", "zones", "weather");
    for model in &listed {
        println!("{:<26} {:>5}  {:<9} {}", model.name, model.zones, model.weather, model.actuated.join(", "));
    }
    Ok(())
}
