//! `octopus calibrate` end to end on the real EnergyPlus: "measured" data
//! made from the office with hidden parameter values plus noise, and a grid
//! that must rank the hidden values first.

use std::collections::BTreeMap;
use std::path::Path;

use octopus::calibrate::{calibrate, CalibrateRequest};
use octopus_building::Sensor;
use octopus_building_tests::repo_root;
use octopus_env::config::{load_model, ConfigFile, ControllerEntry};
use octopus_env::{simulate, Simulation};

/// A free-floating week in May: heating at 15 °C, cooling at 30 °C, so that
/// the zone temperature answers to the envelope and the infiltration.
const PERIOD: &str = "5/8-5/14";
const FIXED: &str = "{ kind = \"fixed\", values = { heating_setpoint = 15.0, cooling_setpoint = 30.0, dimming = 0.0, slat_angle = 90.0, window_opening = 0.0 } }";

#[tokio::test]
async fn calibrate_ranks_the_hidden_parameter_values_first() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let office = repo_root().join("energyplus_models/octopus_office");
    let idf = std::fs::read_to_string(office.join("octopus_office.idf")).unwrap();
    std::fs::write(dir.join("office.idf"), &idf).unwrap();
    let mapping = std::fs::read_to_string(office.join("octopus_office.toml"))
        .unwrap()
        .replace("idf = \"octopus_office.idf\"", "idf = \"office.idf\"");
    std::fs::write(dir.join("office.toml"), &mapping).unwrap();

    // The hidden truth: infiltration 0.08 m³/s, roof insulation 60 mm.
    let hidden =
        octopus_idf::with_field(&idf, "ZoneInfiltration:DesignFlowRate", "Office Infiltration", 4, "0.08").unwrap();
    let hidden = octopus_idf::with_field(&hidden, "Material", "Roof Insulation 120mm", 2, "0.06").unwrap();
    std::fs::write(dir.join("hidden.idf"), hidden).unwrap();
    std::fs::write(dir.join("hidden.toml"), mapping.replace("office.idf", "hidden.idf")).unwrap();
    let controller: ControllerEntry =
        toml::from_str::<BTreeMap<String, ControllerEntry>>(&format!("c = {FIXED}")).unwrap().remove("c").unwrap();
    let truth = simulate(
        Simulation {
            config: ConfigFile::default(),
            model: load_model(&dir.join("hidden.toml")).unwrap(),
            weather: "chicago".into(),
            weather_variation: None,
            period: Some(PERIOD.into()),
            dir: dir.join("truth"),
            energyplus: None,
            record: None,
            connect_timeout_s: None,
            read_timeout_s: None,
        },
        controller,
    )
    .await
    .expect("the hidden model runs");

    // Hourly means of the truth, with a deterministic ±0.2 °C / ±3 % noise.
    let roles = &truth.controller.setup().roles;
    let indoor = roles.sensor_index(Sensor::IndoorTemperature).unwrap();
    let mut hours: BTreeMap<chrono::NaiveDateTime, (f64, f64, f64)> = BTreeMap::new();
    for record in truth.controller.records() {
        let ending = record.clock + chrono::Duration::minutes(45);
        let hour = ending.date().and_hms_opt(chrono::Timelike::hour(&ending), 0, 0).unwrap();
        let entry = hours.entry(hour).or_default();
        entry.0 += record.outputs[indoor];
        entry.1 += record.measures.energy_kwh();
        entry.2 += 1.0;
    }
    let mut csv = String::from("time,indoor_temperature,energy_kwh\n");
    for (i, (hour, (t, e, n))) in hours.iter().enumerate() {
        let noise = (i as f64 * 12.9898).sin();
        csv.push_str(&format!(
            "{},{},{}\n",
            hour.format("%Y-%m-%d %H:%M"),
            t / n + 0.2 * noise,
            e * (1.0 + 0.03 * noise)
        ));
    }
    assert_eq!(hours.len(), 7 * 24);
    std::fs::write(dir.join("measured.csv"), csv).unwrap();

    // A 3 × 3 grid; one infiltration value is not a number, so EnergyPlus
    // fails on those points, which must be reported, not fatal.
    std::fs::write(
        dir.join("calibration.toml"),
        format!(
            "model = \"office.toml\"\ncontroller = {FIXED}\n\
             [[parameter]]\nname = \"infiltration\"\nobject_type = \"ZoneInfiltration:DesignFlowRate\"\nobject = \"Office Infiltration\"\nfield = \"Design Flow Rate\"\nvalues = [0.02, 0.08, \"not-a-number\"]\n\
             [[parameter]]\nname = \"roof insulation\"\nobject_type = \"Material\"\nobject = \"Roof Insulation 120mm\"\nfield = 3\nvalues = [0.24, 0.12, 0.06]\n\
             [measured]\nweather = \"chicago\"\nperiod = \"{PERIOD}\"\ncsv = \"measured.csv\"\n"
        ),
    )
    .unwrap();
    let out = dir.join("calibrated");
    let calibrated = calibrate(CalibrateRequest {
        file: dir.join("calibration.toml"),
        out: out.clone(),
        jobs: 2,
        progress: false,
        exchange: Default::default(),
    })
    .await
    .expect("calibrate runs the grid");
    assert_eq!((calibrated.points, calibrated.failed), (9, 3));
    assert_eq!(
        calibrated.best,
        [("infiltration".to_owned(), "0.08".to_owned()), ("roof insulation".to_owned(), "0.06".to_owned())]
    );
    let ranking = std::fs::read_to_string(out.join("ranking.csv")).unwrap();
    let rows: Vec<Vec<&str>> = ranking.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 10, "a header and one line a point:\n{ranking}");
    assert_eq!(
        rows[0][..7],
        [
            "rank",
            "\"infiltration\"",
            "\"roof insulation\"",
            "\"hourly temperature CV(RMSE) %\"",
            "\"hourly temperature CV(RMSE) % ratio\"",
            "\"hourly energy CV(RMSE) %\"",
            "\"hourly energy CV(RMSE) % ratio\""
        ]
    );
    assert_eq!(rows[1][..3], ["1", "\"0.08\"", "\"0.06\""]);
    assert_eq!(rows[1][7], "0", "the hidden values meet Guideline 14's hourly limits: {ranking}");
    let ratio = |row: &[&str], column: usize| row[column].parse::<f64>().unwrap();
    assert!(ratio(&rows[1], 4) < 0.1 && ratio(&rows[1], 6) < 0.2, "{ranking}");
    assert!(
        rows[7..].iter().all(|row| row[1] == "\"not-a-number\"" && row.last().unwrap().contains("Fatal")),
        "{ranking}"
    );
    let best = std::fs::read_to_string(out.join("best.idf")).unwrap();
    let objects = octopus_idf::objects(&best).unwrap();
    let infiltration = objects.iter().find(|o| o.is("ZoneInfiltration:DesignFlowRate")).unwrap();
    assert_eq!(infiltration.fields[4], "0.08");
    assert!(Path::new(&out.join("ranking.md")).exists());
}
