//! The OCTOPUS office in the real EnergyPlus: each actuator moves the
//! building the way physics says it must, and a user's own IDF becomes
//! controllable through a mapping file alone. These fail, never skip, when
//! EnergyPlus is missing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use octopus_building::{Actuator, Policy, Sensor};
use octopus_building_tests::repo_root;
use octopus_env::config::{load_model, ConfigFile, ControllerEntry};
use octopus_env::{simulate, Outcome, Simulation};

fn office() -> PathBuf {
    repo_root().join("energyplus_models/octopus_office/octopus_office.toml")
}

/// Runs `model` with fixed actuator values over `period` (M/D-M/D of 2017).
async fn run_fixed(model: &Path, period: &str, values: &[(&str, f64)], dir: &Path) -> Outcome<Box<dyn Policy>> {
    let values: BTreeMap<String, f64> = values.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    run(model, period, ControllerEntry::Fixed { values }, dir).await
}

const CHICAGO: &str = "weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw";
const MERCED: &str = "weather/USA_CA_Travis.AFB.745160_TMY3.epw";

async fn run(model: &Path, period: &str, controller: ControllerEntry, dir: &Path) -> Outcome<Box<dyn Policy>> {
    run_with(ConfigFile::default(), model, period, controller, dir).await
}

async fn run_with(
    config: ConfigFile,
    model: &Path,
    period: &str,
    controller: ControllerEntry,
    dir: &Path,
) -> Outcome<Box<dyn Policy>> {
    run_in(CHICAGO, config, model, period, controller, dir).await
}

/// Runs `controller` on `model` over `period` of the weather file `weather`
/// (relative to the repository).
async fn run_in(
    weather: &str,
    config: ConfigFile,
    model: &Path,
    period: &str,
    controller: ControllerEntry,
    dir: &Path,
) -> Outcome<Box<dyn Policy>> {
    let simulation = Simulation {
        config,
        model: load_model(model).unwrap(),
        weather: repo_root().join(weather).to_string_lossy().into_owned(),
        weather_variation: None,
        period: Some(period.into()),
        dir: dir.to_owned(),
        energyplus: None,
        record: None,
        connect_timeout_s: None,
        read_timeout_s: None,
    };
    match simulate(simulation, controller).await {
        Ok(outcome) => outcome,
        Err(error) => panic!("the run in {} failed: {error:#}", dir.display()),
    }
}

/// The sum of a sensor over the run's steps.
fn total(outcome: &Outcome<Box<dyn Policy>>, sensor: Sensor) -> f64 {
    let index = outcome.controller.setup().roles.sensor_index(sensor).expect("the office reports it");
    outcome.controller.records().iter().map(|r| r.outputs[index]).sum()
}

fn mean(outcome: &Outcome<Box<dyn Policy>>, sensor: Sensor) -> f64 {
    total(outcome, sensor) / outcome.controller.records().len() as f64
}

/// The rule-based setpoints and a closed building, for the variations.
const BASE: [(&str, f64); 5] = [
    ("heating_setpoint", 21.1),
    ("cooling_setpoint", 23.3),
    ("dimming", 1.0),
    ("slat_angle", 180.0),
    ("window_opening", 0.0),
];

fn with(changes: &[(&'static str, f64)]) -> Vec<(&'static str, f64)> {
    BASE.iter()
        .map(|&(role, value)| (role, changes.iter().find(|(r, _)| *r == role).map_or(value, |(_, v)| *v)))
        .collect()
}

/// Three working days in January 2017, Monday 9 to Wednesday 11.
const WINTER: &str = "1/9-1/11";
/// Three working days in July 2017, Monday 10 to Wednesday 12.
const SUMMER: &str = "7/10-7/12";

#[tokio::test]
async fn an_open_window_in_winter_lowers_co2_and_raises_heating_energy() {
    let scratch = tempfile::tempdir().unwrap();
    let closed = run_fixed(&office(), WINTER, &with(&[]), &scratch.path().join("closed")).await;
    let open = run_fixed(&office(), WINTER, &with(&[("window_opening", 1.0)]), &scratch.path().join("open")).await;
    assert_eq!(closed.controller.summary().steps, 3 * 96);
    let (co2_closed, co2_open) = (closed.controller.summary().co2.mean, open.controller.summary().co2.mean);
    assert!(co2_open < co2_closed, "CO2 {co2_open} ppm open vs {co2_closed} ppm closed");
    let heat = |o: &Outcome<Box<dyn Policy>>| total(o, Sensor::HeatingCoilEnergy);
    assert!(heat(&open) > heat(&closed), "heating {} J open vs {} J closed", heat(&open), heat(&closed));
}

#[tokio::test]
async fn a_held_window_stays_open_under_the_rule_based_controller_which_keeps_the_rest() {
    let scratch = tempfile::tempdir().unwrap();
    let plain = run(&office(), WINTER, ControllerEntry::RuleBased, &scratch.path().join("plain")).await;
    let holding = ControllerEntry::Holding {
        values: BTreeMap::from([("window_opening".to_string(), 0.25)]),
        controller: Box::new(ControllerEntry::RuleBased),
    };
    let held = run(&office(), WINTER, holding, &scratch.path().join("held")).await;
    let actuators = &held.controller.setup().roles.actuators;
    let at = |role| actuators.iter().position(|a| a.role == role).expect("the office has it");
    let (window, heating) = (at(Actuator::WindowOpening), at(Actuator::HeatingSetpoint));
    for (plain, held) in plain.controller.records().iter().zip(held.controller.records()) {
        assert_eq!(held.applied[window], 0.25, "at {}", held.clock);
        assert_eq!(plain.applied[window], 0.0, "at {}", plain.clock);
        assert_eq!(held.applied[heating], plain.applied[heating], "at {}", held.clock);
    }
    let heat = |o: &Outcome<Box<dyn Policy>>| total(o, Sensor::HeatingCoilEnergy);
    assert!(heat(&held) > heat(&plain), "heating {} J held open vs {} J closed", heat(&held), heat(&plain));
}

#[tokio::test]
async fn the_window_lockout_closes_a_held_window_unless_cooler_air_can_cool_a_room_above_its_heating_setpoint() {
    let scratch = tempfile::tempdir().unwrap();
    // The setback's nights have a low heating setpoint, its days 72 °F;
    // Chicago's 17 July is cool in the morning and hot in the afternoon.
    let controller = ControllerEntry::WindowLockout {
        min_outdoor_c: 15.0,
        heating_margin_k: Some(1.0),
        contact_heating_c: None,
        prevailing_min_c: None,
        controller: Box::new(ControllerEntry::Holding {
            values: BTreeMap::from([("window_opening".to_string(), 0.125)]),
            controller: Box::new(ControllerEntry::rule_based_setback()),
        }),
    };
    let outcome = run(&office(), "7/17-7/17", controller, &scratch.path().join("locked")).await;
    let roles = &outcome.controller.setup().roles;
    let window = roles.actuator_index(Actuator::WindowOpening).unwrap();
    let heating = roles.actuator_index(Actuator::HeatingSetpoint).unwrap();
    let (outdoor, indoor) = (
        roles.sensor_index(Sensor::OutdoorTemperature).unwrap(),
        roles.sensor_index(Sensor::IndoorTemperature).unwrap(),
    );
    let lockout = octopus_building::WindowLockout {
        min_outdoor_c: 15.0,
        heating_margin_k: Some(1.0),
        contact_heating_c: None,
        prevailing_min_c: None,
    };
    let (mut open, mut closed) = (0, 0);
    // Each decision sees the step before it.
    for pair in outcome.controller.records().windows(2) {
        let (seen, step) = (&pair[0].outputs, &pair[1]);
        let allowed = lockout.allows(Some(seen[outdoor]), Some(seen[indoor]), Some(step.applied[heating]));
        assert_eq!(step.applied[window], if allowed { 0.125 } else { 0.0 }, "at {}", step.clock);
        if allowed {
            open += 1
        } else {
            closed += 1
        }
    }
    assert!(open > 0 && closed > 0, "{open} steps open, {closed} closed: the day should have both");
}

/// `controller` under the window lockout at 15 °C, with the contact's
/// heating setpoint and the heating season's limit given.
fn locked_at_15(
    contact_heating_c: Option<f64>,
    prevailing_min_c: Option<f64>,
    controller: ControllerEntry,
) -> ControllerEntry {
    ControllerEntry::WindowLockout {
        min_outdoor_c: 15.0,
        heating_margin_k: None,
        contact_heating_c,
        prevailing_min_c,
        controller: Box::new(controller),
    }
}

#[tokio::test]
async fn the_window_contact_turns_the_heating_down_while_the_window_is_open_and_energyplus_heats_nothing_then() {
    let scratch = tempfile::tempdir().unwrap();
    // Heating at 23 °C all day, as DDQN-HVAC's setpoints keep it near the
    // room's temperature on July nights: with the window held an eighth
    // open on Chicago's cool 1 July, the lockout alone lets the reheat warm
    // the air let in (10.5 kWh that day).
    let held_open = |contact_heating_c| {
        let fixed = ControllerEntry::Fixed {
            values: with(&[("heating_setpoint", 23.0), ("cooling_setpoint", 25.0), ("window_opening", 0.125)])
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect(),
        };
        locked_at_15(contact_heating_c, None, fixed)
    };
    let contact = run(&office(), "7/1-7/1", held_open(Some(15.0)), &scratch.path().join("contact")).await;
    let lockout = run(&office(), "7/1-7/1", held_open(None), &scratch.path().join("lockout")).await;
    let roles = &contact.controller.setup().roles;
    let window = roles.actuator_index(Actuator::WindowOpening).unwrap();
    let heating = roles.actuator_index(Actuator::HeatingSetpoint).unwrap();
    let (heating_seen, heating_coil) =
        (roles.sensor_index(Sensor::HeatingSetpoint).unwrap(), roles.sensor_index(Sensor::HeatingCoilEnergy).unwrap());
    let mut open = 0;
    for (with_contact, without) in contact.controller.records().iter().zip(lockout.controller.records()) {
        assert_eq!(with_contact.applied[window], without.applied[window], "at {}", with_contact.clock);
        let expected = if with_contact.applied[window] > 0.0 { 15.0 } else { without.applied[heating] };
        assert_eq!(with_contact.applied[heating], expected, "at {}", with_contact.clock);
        open += usize::from(with_contact.applied[window] > 0.0);
    }
    assert!(open > 0, "the lockout let the window open on no step of the day");
    // Each step's outputs are what EnergyPlus made of that step's inputs.
    for step in contact.controller.records() {
        assert!((step.outputs[heating_seen] - step.applied[heating]).abs() < 1e-6, "at {}", step.clock);
        if step.applied[window] > 0.0 {
            assert_eq!(step.outputs[heating_coil], 0.0, "heating while the window was open at {}", step.clock);
        }
    }
    let heat = |o: &Outcome<Box<dyn Policy>>| total(o, Sensor::HeatingCoilEnergy);
    assert!(
        heat(&contact) < heat(&lockout),
        "heating {} J with the contact vs {} J without",
        heat(&contact),
        heat(&lockout)
    );
}

#[tokio::test]
async fn the_heating_setback_caps_the_rule_based_heating_outside_the_hvac_hours_and_energyplus_heats_less() {
    let scratch = tempfile::tempdir().unwrap();
    // Saturday 7 to Monday 9 January 2017 in Chicago: a weekend off, then
    // Monday's pre-start from 5:00 and its office hours.
    let capped = ControllerEntry::HeatingSetback { cap_c: 16.67, controller: Box::new(ControllerEntry::RuleBased) };
    let setback = run(&office(), "1/7-1/9", capped, &scratch.path().join("setback")).await;
    let rule_based = run(&office(), "1/7-1/9", ControllerEntry::RuleBased, &scratch.path().join("rule-based")).await;
    let roles = &setback.controller.setup().roles;
    let heating = roles.actuator_index(Actuator::HeatingSetpoint).unwrap();
    let heating_seen = roles.sensor_index(Sensor::HeatingSetpoint).unwrap();
    let hvac_hours = octopus_building::HeatingSetback::with_cap(16.67).hvac_hours;
    let mut capped_steps = 0;
    for (step, free) in setback.controller.records().iter().zip(rule_based.controller.records()) {
        // A record's inputs were chosen at the start of its step.
        let within = hvac_hours.contains(step.clock - chrono::Duration::minutes(15));
        let expected = if within { free.applied[heating] } else { 16.67 };
        assert!((step.applied[heating] - expected).abs() < 1e-9, "at {}", step.clock);
        assert!((step.outputs[heating_seen] - step.applied[heating]).abs() < 1e-6, "at {}", step.clock);
        capped_steps += usize::from(!within);
    }
    assert_eq!(capped_steps, 96 * 2 + 20 + 24, "the weekend, Monday before 5:00 and from 18:00");
    let heat = |o: &Outcome<Box<dyn Policy>>| total(o, Sensor::HeatingCoilEnergy);
    assert!(
        heat(&setback) < 0.8 * heat(&rule_based),
        "heating {} J with the setback vs {} J without",
        heat(&setback),
        heat(&rule_based)
    );
}

#[tokio::test]
async fn the_heating_season_keeps_the_window_shut_on_a_mild_merced_january_afternoon_that_the_lockout_alone_opens() {
    let scratch = tempfile::tempdir().unwrap();
    // Merced's TMY3 21-22 January: a cold day, then an afternoon at 15-17 °C
    // that passes the one-step lockout; the last 24 hours average under 15.
    let held_open = |prevailing_min_c| {
        let setback = ControllerEntry::Holding {
            values: BTreeMap::from([("window_opening".to_string(), 0.125)]),
            controller: Box::new(ControllerEntry::rule_based_setback()),
        };
        locked_at_15(Some(15.0), prevailing_min_c, setback)
    };
    let (config, model) = (ConfigFile::default, office());
    let one_step = run_in(MERCED, config(), &model, "1/21-1/22", held_open(None), &scratch.path().join("one")).await;
    let season = run_in(MERCED, config(), &model, "1/21-1/22", held_open(Some(15.0)), &scratch.path().join("s")).await;
    let roles = &one_step.controller.setup().roles;
    let window = roles.actuator_index(Actuator::WindowOpening).unwrap();
    let indoor = roles.sensor_index(Sensor::IndoorTemperature).unwrap();
    let opened =
        |o: &Outcome<Box<dyn Policy>>| o.controller.records().iter().filter(|r| r.applied[window] > 0.0).count();
    assert!(opened(&one_step) > 0, "the lockout alone opened the window on no step");
    assert_eq!(opened(&season), 0, "the heating season let the window open");
    // Where the lockout alone opened it, the contact let the room cool: shut, it stays warmer.
    let records = one_step.controller.records().iter().zip(season.controller.records());
    for (open, shut) in records.filter(|(open, _)| open.applied[window] > 0.0) {
        assert!(
            shut.outputs[indoor] > open.outputs[indoor],
            "at {}: {} °C shut, {} °C open",
            open.clock,
            shut.outputs[indoor],
            open.outputs[indoor]
        );
    }
}

/// The office with EnergyPlus reporting the visible light its lights give off.
fn office_reporting_light(dir: &Path) -> PathBuf {
    let root = repo_root().join("energyplus_models/octopus_office");
    let idf = std::fs::read_to_string(root.join("octopus_office.idf")).unwrap()
        + "\nOutput:Variable, Office Lights, Lights Visible Radiation Heating Energy, Timestep;\n";
    std::fs::write(dir.join("lit.idf"), idf).unwrap();
    let mapping =
        std::fs::read_to_string(root.join("octopus_office.toml")).unwrap().replace("octopus_office.idf", "lit.idf");
    std::fs::write(dir.join("lit.toml"), mapping).unwrap();
    dir.join("lit.toml")
}

#[tokio::test]
async fn lights_at_zero_use_no_energy_and_give_less_light() {
    let scratch = tempfile::tempdir().unwrap();
    let model = office_reporting_light(scratch.path());
    // EnergyPlus's own output files are asked for: the check reads eplusout.eso.
    let mut config = ConfigFile::default();
    config.energyplus.keep_output = Some(true);
    let fixed = |values: Vec<(&str, f64)>| ControllerEntry::Fixed {
        values: values.into_iter().map(|(k, v)| (k.to_owned(), v)).collect(),
    };
    let on = run_with(config.clone(), &model, WINTER, fixed(with(&[])), &scratch.path().join("on")).await;
    let off = run_with(config, &model, WINTER, fixed(with(&[("dimming", 0.0)])), &scratch.path().join("off")).await;
    assert_eq!(off.controller.summary().lights_kwh, 0.0);
    assert!(on.controller.summary().lights_kwh > 0.0);
    // What EnergyPlus itself says of the light: the lamps' visible output
    // goes to zero, and the daylight at the desk does not depend on them.
    let visible = |name: &str| -> f64 {
        octopus_building_tests::eso_series(
            &scratch.path().join(name).join("eplusout.eso"),
            "Lights Visible Radiation Heating Energy",
        )
        .iter()
        .sum()
    };
    assert_eq!(visible("off"), 0.0);
    assert!(visible("on") > 1e6, "{} J of visible light with the lights on", visible("on"));
    let (day_on, day_off) = (mean(&on, Sensor::DaylightIlluminance), mean(&off, Sensor::DaylightIlluminance));
    assert!((day_on - day_off).abs() <= 0.01 * day_on.max(1e-9), "daylight {day_on} lux on vs {day_off} lux off");
    let (lux_on, lux_off) = (on.controller.summary().illuminance.mean, off.controller.summary().illuminance.mean);
    assert!(lux_off < lux_on, "illuminance {lux_off} lux off vs {lux_on} lux on");
}

#[tokio::test]
async fn a_closed_blind_lets_in_less_daylight_than_one_at_120_degrees() {
    let scratch = tempfile::tempdir().unwrap();
    let closed = run_fixed(&office(), SUMMER, &with(&[]), &scratch.path().join("closed")).await;
    let tilted = run_fixed(&office(), SUMMER, &with(&[("slat_angle", 120.0)]), &scratch.path().join("tilted")).await;
    let (dark, light) = (mean(&closed, Sensor::DaylightIlluminance), mean(&tilted, Sensor::DaylightIlluminance));
    assert!(dark < light, "daylight {dark} lux at 180° vs {light} lux at 120°");
    assert_eq!(mean(&closed, Sensor::BlindAngle), 180.0, "EnergyPlus applied the slat angle");
}

#[tokio::test]
async fn a_higher_winter_heating_setpoint_raises_heating_energy_and_pmv() {
    let scratch = tempfile::tempdir().unwrap();
    let cool = run_fixed(
        &office(),
        WINTER,
        &with(&[("heating_setpoint", 19.0), ("cooling_setpoint", 26.0)]),
        &scratch.path().join("19"),
    )
    .await;
    let warm = run_fixed(
        &office(),
        WINTER,
        &with(&[("heating_setpoint", 23.0), ("cooling_setpoint", 26.0)]),
        &scratch.path().join("23"),
    )
    .await;
    let heat = |o: &Outcome<Box<dyn Policy>>| total(o, Sensor::HeatingCoilEnergy);
    assert!(heat(&warm) > heat(&cool), "heating {} J at 23 °C vs {} J at 19 °C", heat(&warm), heat(&cool));
    let (pmv_cool, pmv_warm) = (cool.controller.summary().pmv.mean, warm.controller.summary().pmv.mean);
    assert!(pmv_warm > pmv_cool, "PMV {pmv_warm} at 23 °C vs {pmv_cool} at 19 °C");
}

#[tokio::test]
async fn energyplus_writes_its_own_output_files_only_when_asked() {
    use clap::Parser;
    let scratch = tempfile::tempdir().unwrap();
    for (flags, kept) in [(&[][..], false), (&["--energyplus-output"][..], true)] {
        let dir = scratch.path().join(if kept { "kept" } else { "quiet" });
        let mut args = vec!["octopus", "run", "--period", "1/9-1/9", "--out", dir.to_str().unwrap()];
        args.extend(flags);
        octopus::run(octopus::Cli::parse_from(args)).await.unwrap_or_else(|e| panic!("{e:#}"));
        for file in ["eplusout.eso", "eplusout.eio", "eplusout.rdd", "eplusout.audit"] {
            assert_eq!(dir.join(file).exists(), kept, "{file} with {flags:?}");
        }
        for file in ["eplusout.err", "summary.json", "steps.csv", "in.idf"] {
            assert!(dir.join(file).exists(), "{file} with {flags:?}");
        }
    }
}

#[tokio::test]
async fn the_rule_based_controller_runs_the_office_and_fills_every_output_file() {
    use clap::Parser;
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path().join("rule-based");
    // The command's own path, as `octopus run` takes it.
    let args = ["octopus", "run", "--period", WINTER, "--out", dir.to_str().unwrap()];
    octopus::run(octopus::Cli::parse_from(args)).await.unwrap_or_else(|e| panic!("{e:#}"));

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!((json["steps"].as_u64(), json["exchanges"].as_u64()), (Some(3 * 96), Some(3 * 96 + 1)));
    // 8:00 to 18:00 on three weekdays.
    assert_eq!(json["occupied_steps"].as_u64(), Some(3 * 40));
    assert_eq!((json["controller"].as_str(), json["mode"].as_str()), (Some("rule-based"), Some("run")));
    let number = |value: &serde_json::Value| value.as_f64().unwrap();
    // Lights at full output in office hours: 10 W/m² × 100 m² × 30 h.
    assert!((number(&json["lights_kwh"]) - 30.0).abs() < 0.5, "{} kWh of lights", json["lights_kwh"]);
    assert!(number(&json["hvac_kwh"]) > 0.0);

    let mut summary = csv::Reader::from_path(dir.join("summary.csv")).unwrap();
    let headers = summary.headers().unwrap().clone();
    let row = summary.records().next().unwrap().unwrap();
    let field = |name: &str| row[headers.iter().position(|h| h == name).unwrap()].parse::<f64>().unwrap();
    for (column, json_value) in [
        ("energy_kwh", &json["energy_kwh"]),
        ("pmv_mean", &json["pmv"]["mean"]),
        ("illuminance_violation_rate", &json["illuminance"]["violation_rate"]),
        ("co2_mean", &json["co2"]["mean"]),
    ] {
        assert_eq!(field(column), number(json_value), "summary.csv {column} against summary.json");
    }

    // steps.csv: every step, the actions in effect, and the totals it adds up to.
    let mut steps = csv::Reader::from_path(dir.join("steps.csv")).unwrap();
    let headers = steps.headers().unwrap().clone();
    let column = |name: &str| headers.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let rows: Vec<csv::StringRecord> = steps.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3 * 96);
    let value = |row: &csv::StringRecord, name: &str| row[column(name)].parse::<f64>().unwrap();
    assert!(rows.iter().all(|r| value(r, "action_window_opening") == 0.0 && value(r, "action_slat_angle") == 180.0));
    let energy: f64 = rows.iter().map(|r| value(r, "energy_kwh")).sum();
    assert!((energy - number(&json["energy_kwh"])).abs() < 1e-6, "steps add to {energy} kWh");
    let occupied: Vec<&csv::StringRecord> = rows.iter().filter(|r| value(r, "occupied") == 1.0).collect();
    assert_eq!(occupied.len(), 120);
    let pmv = occupied.iter().map(|r| value(r, "pmv")).sum::<f64>() / 120.0;
    assert!((pmv - number(&json["pmv"]["mean"])).abs() < 1e-9, "occupied PMV {pmv} against the summary's");
    assert_eq!(&rows[0][column("datetime")], "2017-01-09 00:15:00");
}

#[tokio::test]
async fn a_users_own_idf_runs_through_a_mapping_file_alone() {
    let lab = repo_root().join("tests/models/lab.toml");
    let original = std::fs::read(repo_root().join("tests/models/lab.idf")).unwrap();
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path().join("lab");
    let outcome = run(&lab, "1/9-1/10", ControllerEntry::RuleBased, &dir).await;
    assert_eq!(outcome.controller.summary().steps, 2 * 96);
    assert!(outcome.controller.summary().hvac_kwh > 0.0);
    assert_eq!(
        std::fs::read(repo_root().join("tests/models/lab.idf")).unwrap(),
        original,
        "the user's file is untouched"
    );
    let copy = std::fs::read_to_string(dir.join("in.idf")).unwrap();
    let objects = octopus_idf_objects(&copy);
    assert!(objects
        .iter()
        .any(|(class, name)| class == "ExternalInterface:Schedule" && name == "Lab Heating Setpoint"));
    assert!(objects.iter().any(|(class, name)| class == "ExternalInterface" && name == "PtolemyServer"));
    // The indoor temperature followed the rule-based heating setpoint.
    let indoor = outcome.controller.setup().roles.sensor_index(Sensor::IndoorTemperature).unwrap();
    let coldest = outcome.controller.records().iter().map(|r| r.outputs[indoor]).fold(f64::INFINITY, f64::min);
    assert!(coldest > 20.9, "coldest step {coldest} °C");
}

#[tokio::test]
async fn a_misspelt_name_in_a_mapping_fails_before_energyplus_starts() {
    let scratch = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_root().join("tests/models/lab.toml"))
        .unwrap()
        .replace("idf = \"lab.idf\"", &format!("idf = {:?}", repo_root().join("tests/models/lab.idf")))
        .replace("\"Lab Cooling SP\"", "\"Lab Cooling Setpoint\"");
    let mapping = scratch.path().join("misspelt.toml");
    std::fs::write(&mapping, text).unwrap();
    let dir = scratch.path().join("never");
    let simulation = Simulation {
        config: ConfigFile::default(),
        model: load_model(&mapping).unwrap(),
        weather: "chicago".into(),
        weather_variation: None,
        period: Some("1/9-1/10".into()),
        dir: dir.clone(),
        energyplus: None,
        record: None,
        connect_timeout_s: None,
        read_timeout_s: None,
    };
    let error = format!(
        "{:#}",
        simulate(simulation, ControllerEntry::RuleBased).await.err().expect("a misspelt schedule fails")
    );
    assert!(error.contains("cooling_setpoint: no schedule named \"Lab Cooling Setpoint\""), "{error}");
    assert!(error.contains("did you mean one of \"Lab Cooling SP\""), "{error}");
    assert!(!dir.exists(), "nothing was run");
}

fn octopus_idf_objects(text: &str) -> Vec<(String, String)> {
    octopus_idf::objects(text)
        .unwrap()
        .into_iter()
        .map(|o| (o.class.clone(), o.name().unwrap_or("").to_owned()))
        .collect()
}

/// Slats closed (180°) until `at`, then level (90°); the rest as [`BASE`].
struct SlatSwitch {
    at: chrono::NaiveDateTime,
}

impl Policy for SlatSwitch {
    fn act(
        &mut self,
        context: &octopus_building::Context<'_>,
    ) -> Result<octopus_building::Actuation, octopus_control::ControlError> {
        let mut actuation = octopus_building::Actuation::default();
        for (role, value) in with(&[("slat_angle", if context.clock >= self.at { 90.0 } else { 180.0 })]) {
            actuation.set(octopus_building::Actuator::from_name(role).unwrap(), value);
        }
        Ok(actuation)
    }
}

/// The office's IDF without its ShadowCalculation (EnergyPlus's periodic
/// default), mapped as the office is: a user's model whose slats Octopus moves.
fn office_with_periodic_shading(dir: &Path) -> PathBuf {
    let root = repo_root().join("energyplus_models/octopus_office");
    let idf = std::fs::read_to_string(root.join("octopus_office.idf")).unwrap();
    let shadow = octopus_idf::objects(&idf).unwrap().into_iter().find(|o| o.is("ShadowCalculation")).unwrap();
    std::fs::write(dir.join("periodic.idf"), format!("{}{}", &idf[..shadow.span.start], &idf[shadow.span.end..]))
        .unwrap();
    let mapping = std::fs::read_to_string(root.join("octopus_office.toml"))
        .unwrap()
        .replace("idf = \"octopus_office.idf\"", "idf = \"periodic.idf\"");
    std::fs::write(dir.join("periodic.toml"), mapping).unwrap();
    dir.join("periodic.toml")
}

/// EnergyPlus 25.2's daylight through a blind answers to a slat change in
/// steps (measured here, and the same with an EMS actuator set before the
/// heat balance): the first step after the change still shows the old
/// angle's daylight, and from the second step on EnergyPlus interpolates
/// between the hour's daylight factors, the one at the hour's start still
/// at the old angle, so the daylight reaches the new angle's value at the
/// next full hour. Switched at 10:00: 1 % of the new value at 10:15, 52 % at
/// 10:30, 77 % at 10:45, 100 % at 11:00.
/// (The one-step lag is EnergyPlus's issue #4266, open.) The issue that
/// asked for this test wanted the new value within one step; EnergyPlus
/// cannot give it, so this pins down what it does give.
#[tokio::test]
async fn daylight_follows_a_slat_change_by_the_next_full_hour() {
    let scratch = tempfile::tempdir().unwrap();
    let level = run_fixed(&office(), WINTER, &with(&[("slat_angle", 90.0)]), &scratch.path().join("level")).await;
    let series = |records: &[octopus_building::StepRecord], roles: &octopus_building::RoleMap, sensor| {
        let index = roles.sensor_index(sensor).unwrap();
        records.iter().map(|r| (r.clock, r.outputs[index])).collect::<BTreeMap<_, _>>()
    };
    let roles = level.controller.setup().roles.clone();
    let reference = series(level.controller.records(), &roles, Sensor::DaylightIlluminance);
    let step = chrono::Duration::minutes(15);
    // The office as shipped, and a user's copy of it with periodic shading,
    // which the controllable copy must switch to per-step updates; on the
    // hour, and at a quarter to (the longest wait).
    for model in [office(), office_with_periodic_shading(scratch.path())] {
        for minute in [0, 45] {
            let name = format!("{}-{minute}", model.file_stem().unwrap().to_string_lossy());
            let switch_at = chrono::NaiveDate::from_ymd_opt(2017, 1, 10).unwrap().and_hms_opt(10, minute, 0).unwrap();
            let prepared = octopus_env::prepare(
                Simulation {
                    config: ConfigFile::default(),
                    model: load_model(&model).unwrap(),
                    weather: "chicago".into(),
                    weather_variation: None,
                    period: Some(WINTER.into()),
                    dir: scratch.path().join(&name),
                    energyplus: None,
                    record: None,
                    connect_timeout_s: None,
                    read_timeout_s: None,
                },
                None,
            )
            .await
            .unwrap();
            let setup = prepared.setup().unwrap();
            let mut controller = octopus_building::BuildingController::new(setup, SlatSwitch { at: switch_at });
            octopus_env::execute(&prepared, &mut controller, octopus_env::simulation::Company::Alone)
                .await
                .unwrap_or_else(|e| panic!("{name}: {e:#}"));
            let daylight = series(controller.records(), &roles, Sensor::DaylightIlluminance);
            let angle = series(controller.records(), &roles, Sensor::BlindAngle);
            assert!(daylight[&switch_at] < 5.0, "{name}: {} lux before the switch", daylight[&switch_at]);
            assert!(reference[&switch_at] > 20.0, "{name}: {} lux at 90°", reference[&switch_at]);
            assert_eq!(angle[&switch_at], 180.0);
            let second = switch_at + step * 2;
            let full_hour = second + step * ((4 - chrono::Timelike::minute(&second) / 15) % 4) as i32;
            let mut at = switch_at + step;
            let mut previous = daylight[&switch_at];
            while at <= switch_at + chrono::Duration::hours(2) {
                assert_eq!(angle[&at], 90.0, "{name}: EnergyPlus applied the angle sent for the step to {at}");
                let (got, want) = (daylight[&at], reference[&at]);
                if at >= second {
                    assert!(
                        got > previous + 0.2 * (want - previous).max(0.0) || got >= 0.85 * want,
                        "{name} at {at}: {got} lux, still at the old angle's {previous}"
                    );
                }
                if at >= full_hour {
                    assert!(
                        (got - want).abs() <= 0.15 * want,
                        "{name} at {at}: {got} lux after the switch vs {want} lux at 90°"
                    );
                }
                previous = got;
                at += step;
            }
        }
    }
}
