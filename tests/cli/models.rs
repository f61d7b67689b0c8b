//! The bundled models by name: `octopus models` lists them, `--model NAME`
//! runs one, and a model description's `weather` is its runs' default.

use std::process::Command;

use crate::{last_json, repo};

fn octopus(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_octopus")).args(args).current_dir(repo()).output().expect("octopus runs")
}

#[test]
fn models_lists_the_bundled_models_and_model_runs_one_by_name() {
    let listed = last_json(&octopus(&["models", "--json"]));
    let office =
        listed.as_array().unwrap().iter().find(|m| m["name"] == "octopus_office").expect("the office is listed");
    assert_eq!(office["zones"], 1);
    assert_eq!(office["weather"], "chicago");
    assert_eq!(
        office["actuated"],
        serde_json::json!(["heating_setpoint", "cooling_setpoint", "dimming", "slat_angle", "window_opening"])
    );
    assert!(listed.as_array().unwrap().iter().all(|m| m["name"] != "calibration"), "a calibration file is no model");

    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("run");
    let run = last_json(&octopus(&[
        "run",
        "--model",
        "test_zone",
        "--period",
        "1/9-1/9",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert_eq!((run["model"].as_str(), run["steps"].as_u64()), (Some("test_zone"), Some(96)), "{run}");

    let unknown = octopus(&["run", "--model", "tset_zone", "--period", "1/9-1/9"]);
    let said = String::from_utf8_lossy(&unknown.stderr);
    assert!(!unknown.status.success() && said.contains("no bundled model of that name (bundled: "), "{said}");
    assert!(said.contains("test_zone"), "the names it knows: {said}");
}

#[test]
fn a_model_descriptions_weather_is_its_runs_default() {
    let scratch = tempfile::tempdir().unwrap();
    for file in ["lab.idf", "lab.toml"] {
        std::fs::copy(repo().join("tests/models").join(file), scratch.path().join(file)).unwrap();
    }
    let mapping = std::fs::read_to_string(scratch.path().join("lab.toml")).unwrap();
    std::fs::write(scratch.path().join("lab.toml"), format!("weather = \"merced\"\n{mapping}")).unwrap();
    let model = scratch.path().join("lab.toml");
    let out = scratch.path().join("run");
    let run = last_json(&octopus(&[
        "run",
        "--model",
        model.to_str().unwrap(),
        "--period",
        "1/9-1/9",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(run["weather"].as_str().unwrap().starts_with("Travis AFB"), "{run}");
    let chosen = last_json(&octopus(&[
        "run",
        "--model",
        model.to_str().unwrap(),
        "--weather",
        "chicago",
        "--period",
        "1/9-1/9",
        "--json",
        "--out",
        scratch.path().join("chosen").to_str().unwrap(),
    ]));
    assert!(chosen["weather"].as_str().unwrap().starts_with("Chicago"), "--weather still chooses: {chosen}");
}

#[test]
fn a_bundled_model_that_does_not_load_is_left_out_with_why_and_the_others_listed() {
    let home = tempfile::tempdir().unwrap();
    let zone = home.path().join("energyplus_models/test_zone");
    std::fs::create_dir_all(&zone).unwrap();
    for file in ["test_zone.toml", "test_zone.idf"] {
        std::fs::copy(repo().join("energyplus_models/test_zone").join(file), zone.join(file)).unwrap();
    }
    let broken = home.path().join("energyplus_models/broken");
    std::fs::create_dir_all(&broken).unwrap();
    let mapping = std::fs::read_to_string(zone.join("test_zone.toml")).unwrap();
    std::fs::write(broken.join("broken.toml"), mapping.replace("test_zone.idf", "missing.idf")).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_octopus"))
        .args(["models", "--json"])
        .env("OCTOPUS_HOME", home.path())
        .output()
        .expect("octopus runs");
    let listed = last_json(&output);
    let names: Vec<&str> = listed.as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["test_zone"]);
    let said = String::from_utf8_lossy(&output.stderr);
    assert!(said.contains("broken.toml is left out") && said.contains("missing.idf"), "{said}");
}
