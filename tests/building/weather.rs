//! Varied weather on the real EnergyPlus: the written file is what
//! EnergyPlus runs, hour for hour.

use octopus_building::Sensor;
use octopus_building_tests::repo_root;
use octopus_env::config::{load_model, ConfigFile, ControllerEntry};
use octopus_env::{simulate, Simulation};
use octopus_weather::{Epw, Field, OrnsteinUhlenbeck, Variation};

#[tokio::test]
async fn energyplus_runs_the_varied_weather_file() {
    let scratch = tempfile::tempdir().unwrap();
    let variation =
        Variation { temperature: OrnsteinUhlenbeck { sigma: 3.0, mu: 0.0, tau_hours: 12.0 }, solar_spread: 0.0 };
    let run = |name: &str, variation: Option<(Variation, u64)>| {
        let dir = scratch.path().join(name);
        async move {
            simulate(
                Simulation {
                    config: ConfigFile::default(),
                    model: load_model(&repo_root().join("energyplus_models/octopus_office/octopus_office.toml"))
                        .unwrap(),
                    weather: "chicago".into(),
                    weather_variation: variation,
                    period: Some("1/9-1/10".into()),
                    dir,
                    energyplus: None,
                    record: None,
                    connect_timeout_s: None,
                    read_timeout_s: None,
                },
                ControllerEntry::RuleBased,
            )
            .await
            .unwrap_or_else(|e| panic!("{e:#}"))
        }
    };
    let plain = run("plain", None).await;
    let varied = run("varied", Some((variation, 1_000_007))).await;
    assert!(varied.weather_label.contains("varied (seed 1000007)"), "{}", varied.weather_label);
    let written = Epw::read(&scratch.path().join("varied.epw")).expect("the varied file is kept beside the run");
    let original = Epw::read(&repo_root().join("weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw")).unwrap();
    let index = plain.controller.setup().roles.sensor_index(Sensor::OutdoorTemperature).unwrap();
    let mut compared = 0;
    let mut moved = 0.0;
    for (a, b) in plain.controller.records().iter().zip(varied.controller.records()) {
        assert_eq!(a.clock, b.clock);
        if chrono::Timelike::minute(&a.clock) != 0 {
            continue;
        }
        // At the hour EnergyPlus reports the file's value for the hour that ends then.
        let hour = chrono::Timelike::hour(&a.clock);
        let (month, day, ending) = if hour == 0 {
            let before = a.clock - chrono::Duration::hours(1);
            (chrono::Datelike::month(&before), chrono::Datelike::day(&before), 24)
        } else {
            (chrono::Datelike::month(&a.clock), chrono::Datelike::day(&a.clock), hour)
        };
        let file = |epw: &Epw| epw.dry_bulb_at(month, day, ending).unwrap();
        assert!(
            (a.outputs[index] - file(&original)).abs() < 0.06,
            "{}: {} vs TMY3 {}",
            a.clock,
            a.outputs[index],
            file(&original)
        );
        assert!(
            (b.outputs[index] - file(&written)).abs() < 0.06,
            "{}: {} vs varied {}",
            b.clock,
            b.outputs[index],
            file(&written)
        );
        moved += (b.outputs[index] - a.outputs[index]).abs();
        compared += 1;
    }
    assert_eq!(compared, 48);
    assert!(moved / compared as f64 > 0.5, "the noise moved the outdoor temperature by {} °C on average", moved / 48.0);
    let dew = written
        .records
        .iter()
        .zip(&original.records)
        .filter(|(w, o)| w.get(Field::DewPoint).unwrap() != o.get(Field::DewPoint).unwrap())
        .count();
    assert!(dew > 8000, "the dew point moved with the dry bulb in {dew} hours");
}
