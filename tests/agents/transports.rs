//! The two ways EnergyPlus runs, side by side: over the BCVTB socket (a
//! spawned `energyplus`) and through `libenergyplusapi` in its worker. The same
//! controller over the same month must see the same building: every value
//! of every step, and the summary's energy, PMV, illuminance and CO2.
//!
//! BCVTB carries numbers as text with 15 significant digits (EnergyPlus's
//! `%.15e`), the API as doubles; the tolerance is what that rounding allows.

use std::path::Path;
use std::process::Command;

use crate::shipped::{agents, octopus, repo};

/// BCVTB's text keeps 15 significant digits; a step's arithmetic on them
/// (the reward's sums) adds a few units in the last place.
const TEXT_ROUNDING: f64 = 1e-13;

/// steps.csv's rows, each value by its column's name.
type Steps = Vec<std::collections::BTreeMap<String, String>>;

/// `run` (or `eval`, for an agent) over Chicago's January on `transport`:
/// the JSON summary and the steps.csv rows.
fn month(args: &[&str], transport: &str, out: &Path) -> (serde_json::Value, Steps) {
    let output = Command::new(octopus())
        .current_dir(repo())
        .args(args)
        .args(["--weather", "chicago", "--period", "january", "--json", "--transport", transport, "--out"])
        .arg(out)
        .output()
        .expect("octopus runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{args:?} {transport}: {}\n{stdout}", String::from_utf8_lossy(&output.stderr));
    let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).expect("one JSON object");
    assert_eq!(json["timing"]["transport"], transport, "the summary says which transport ran");
    let rows = csv::Reader::from_path(out.join("steps.csv"))
        .expect("steps.csv")
        .deserialize()
        .map(|row| row.expect("a steps.csv row"))
        .collect();
    (json, rows)
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-12)
}

fn assert_same_building(what: &str, scratch: &Path, args: &[&str]) {
    let (api, api_rows) = month(args, "api", &scratch.join(format!("{what}-api")));
    let (bcvtb, bcvtb_rows) = month(args, "bcvtb", &scratch.join(format!("{what}-bcvtb")));
    assert_eq!(api["steps"], 2976, "{what}: January's 31 days of 15-minute steps");
    assert_eq!(api["exchanges"], bcvtb["exchanges"], "{what}: the exchange after the last step too");
    assert_eq!(api_rows.len(), bcvtb_rows.len());
    // Paired by name: a transport that wrote its columns in another order
    // (or another set of them) fails here, not as a value off by far.
    let columns = |rows: &Steps| rows[0].keys().cloned().collect::<Vec<_>>();
    assert_eq!(columns(&api_rows), columns(&bcvtb_rows), "{what}: the same columns");
    assert!(columns(&api_rows).len() > 10, "{what}: {:?}", columns(&api_rows));
    for (step, (a, b)) in api_rows.iter().zip(&bcvtb_rows).enumerate() {
        for (column, x) in a {
            let y = &b[column];
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => {
                    assert!(relative(x, y) <= TEXT_ROUNDING, "{what}: step {step}, column {column}: {x} against {y}")
                }
                _ => assert_eq!(x, y, "{what}: step {step}, column {column}"),
            }
        }
    }
    let value = |json: &serde_json::Value, path: &[&str]| {
        path.iter().fold(json, |v, key| &v[key]).as_f64().unwrap_or_else(|| panic!("{what}: no {path:?}"))
    };
    for path in [
        &["energy_kwh"][..],
        &["hvac_kwh"],
        &["lights_kwh"],
        &["heating_kwh"],
        &["cooling_kwh"],
        &["fans_kwh"],
        &["pmv", "mean"],
        &["pmv", "violation_rate"],
        &["illuminance", "mean"],
        &["illuminance", "violation_rate"],
        &["co2", "mean"],
        &["co2", "violation_rate"],
    ] {
        let (a, b) = (value(&api, path), value(&bcvtb, path));
        assert!(relative(a, b) <= TEXT_ROUNDING, "{what}: {path:?} {a} through the API against {b} over BCVTB");
    }
}

#[test]
fn the_rule_based_and_a_shipped_agent_see_the_same_building_over_both_transports() {
    let scratch = tempfile::tempdir().unwrap();
    assert_same_building("rule-based", scratch.path(), &["run", "--controller", "rule-based"]);
    let bdq = agents("chicago").join("bdq");
    assert_same_building("bdq", scratch.path(), &["eval", "--checkpoint", bdq.to_str().unwrap()]);
}
