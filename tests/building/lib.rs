//! Shared by the building and training tests.

use std::path::{Path, PathBuf};

/// The checkout's root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).expect("tests/building sits two folders down").to_owned()
}

/// Every time-step value of the first variable in `eplusout.eso` whose
/// `KEY,Name [unit]` contains `name`, in order: a check on what EnergyPlus
/// itself wrote, beside what the socket carried.
pub fn eso_series(eso: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(eso).unwrap_or_else(|e| panic!("cannot read {}: {e}", eso.display()));
    let (dictionary, data) = text.split_once("End of Data Dictionary").expect("an eso has a dictionary");
    let id = dictionary
        .lines()
        .find_map(|line| {
            let mut fields = line.splitn(3, ',');
            let id = fields.next()?;
            let label = fields.nth(1)?;
            (id.parse::<u32>().ok()? > 6 && label.contains(name)).then(|| id.to_owned())
        })
        .unwrap_or_else(|| panic!("no variable like {name:?} in {}", eso.display()));
    data.lines()
        .filter_map(|line| {
            line.split_once(',').filter(|(head, _)| *head == id).map(|(_, value)| value.trim().parse().unwrap())
        })
        .collect()
}
