//! The bundled models by name: `octopus models` lists them, `--model NAME`
//! runs one, and a model description's `weather` is its runs' default.

use std::path::Path;
use std::process::Command;

use crate::{last_json, repo, run_one_day, run_one_day_with};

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

/// Every bundled model over one winter day, on both transports: a step per
/// zone time step, energy, and the same summary to 1e-9 either way.
#[test]
fn every_bundled_model_runs_a_winter_day_alike_over_both_transports() {
    let listed = last_json(&octopus(&["models", "--json"]));
    let scratch = tempfile::tempdir().unwrap();
    for model in listed.as_array().unwrap() {
        let name = model["name"].as_str().unwrap();
        let run = |transport: &str| {
            let out = scratch.path().join(format!("{name}-{transport}"));
            last_json(&run_one_day(Path::new(name), transport, &out))
        };
        let (bcvtb, api) = (run("bcvtb"), run("api"));
        let per_hour = model["steps_per_hour"].as_u64().unwrap();
        assert_eq!(
            bcvtb["steps"].as_u64().unwrap(),
            24 * per_hour,
            "{name}: a day of {per_hour} zone time steps an hour"
        );
        assert!(bcvtb["energy_kwh"].as_f64().unwrap() > 0.0, "{name}: {bcvtb}");
        // The same summary to 1e-9: BCVTB's text and the API's doubles
        // may part in the last digits of a standard deviation.
        let mut compared = 0;
        for key in ["steps", "energy_kwh", "hvac_kwh", "lights_kwh", "heating_kwh", "cooling_kwh", "fans_kwh"]
            .map(|key| vec![key])
            .into_iter()
            .chain(["pmv", "illuminance", "co2"].into_iter().flat_map(|measure| {
                ["mean", "std", "violation_rate", "occupied_steps"].map(|stat| vec![measure, stat])
            }))
            .chain(
                ["tdis_kh", "idis_ppmh", "ener_kwh_m2", "cost_per_m2", "emis_kg_m2", "pele_kw_m2"]
                    .map(|kpi| vec!["kpis", kpi]),
            )
        {
            let value = |summary: &serde_json::Value| {
                key.iter()
                    .fold(summary, |value, part| &value[part])
                    .as_f64()
                    .unwrap_or_else(|| panic!("{name}: {key:?}"))
            };
            let (a, b) = (value(&bcvtb), value(&api));
            assert!((a - b).abs() <= 1e-9 * a.abs().max(1.0), "{name}: {key:?} {a} over BCVTB, {b} over the API");
            compared += 1;
        }
        assert_eq!(compared, 25);
    }
    assert!(
        listed.as_array().unwrap().iter().any(|m| m["name"] == "doe_small_office"),
        "the DOE small office is bundled"
    );
}

/// Guards one action over several schedules, end to end, over both
/// transports: the warehouse's fine storage has its own heating schedule;
/// mapped beside the office's under one `heating_setpoint`, its thermostat
/// reads the action's value. A role's entries that read different
/// variables (a list of tables) are summed too.
#[test]
fn one_action_drives_every_schedule_its_role_names() {
    let scratch = tempfile::tempdir().unwrap();
    let idf = repo().join("energyplus_models/doe_warehouse/doe_warehouse.idf");
    let mapping = |schedules: &str| {
        format!(
            r#"idf = {idf:?}
[actuators]
heating_setpoint = {{ {schedules}, min = 10.0, max = 30.0, initial = 17.0 }}
[sensors]
indoor_temperature = {{ key = "FineStorage", variable = "Zone Mean Air Temperature" }}
heating_setpoint = {{ key = "FineStorage", variable = "Zone Thermostat Heating Setpoint Temperature" }}
heating_coil_energy = [
  {{ key = "FURNACE_PACU_CAV_2:2_Unitary_Package_HeatCoil", variable = "Heating Coil NaturalGas Energy" }},
  {{ key = "FURNACE_PACU_CAV_2:2_Unitary_Package_fan", variable = "Fan Electricity Energy" }},
]
"#
        )
    };
    let run = |name: &str, schedules: &str, transport: &str| {
        let description = scratch.path().join(format!("{name}.toml"));
        std::fs::write(&description, mapping(schedules)).unwrap();
        let out = scratch.path().join(format!("{name}-{transport}"));
        let summary = last_json(&run_one_day_with(&description, transport, &out, &["--set", "heating_setpoint=17.25"]));
        let steps = std::fs::read_to_string(out.join("steps.csv")).unwrap();
        let mut rows = steps.lines().map(|line| line.split(',').map(str::to_owned).collect::<Vec<_>>());
        let header = rows.next().unwrap();
        let column =
            |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name} in {header:?}"));
        let read = column("heating_setpoint");
        let setpoints: Vec<f64> = rows.skip(1).map(|row| row[read].parse().unwrap()).collect();
        (summary, header, setpoints)
    };
    for transport in ["bcvtb", "api"] {
        let (summary, header, setpoints) =
            run("both", r#"schedules = ["HTGSETP_SCH", "HTGSETP_FineStorage_SCH"]"#, transport);
        assert!(setpoints.iter().all(|&c| c == 17.25), "{transport}: fine storage reads {setpoints:?}");
        for column in ["action_heating_setpoint[HTGSETP_SCH]", "action_heating_setpoint[HTGSETP_FineStorage_SCH]"] {
            assert!(header.iter().any(|h| h == column), "{column} in {header:?}");
        }
        assert!(
            header.iter().any(|h| h == "heating_coil_energy[FURNACE_PACU_CAV_2:2_Unitary_Package_fan]"),
            "{header:?}"
        );
        assert!(summary["heating_kwh"].as_f64().unwrap() > 0.0, "{summary}");
        let (_, _, own) = run("office", r#"schedule = "HTGSETP_SCH""#, transport);
        assert!(own.iter().any(|&c| c != 17.25), "{transport}: fine storage keeps its own schedule alone");
    }
}
