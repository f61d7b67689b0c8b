//! The bundled weather and the checkout its names are found in.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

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
    ("stockholm", "weather/SWE_Stockholm.Arlanda.024600_IWEC.epw", "Stockholm Arlanda IWEC"),
];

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
