//! BOPTEST's KPIs on a run: `run --json`'s `kpis`, recomputed here from
//! the run's own `steps.csv`, and the comfort bands and tariff a model's
//! description gives.

use std::path::Path;
use std::process::Command;

use crate::{last_json, repo, run_one_day};

/// A cold day for the office (heating held at 19 °C, the window half open)
/// on the model description `model`, over the API: its `--json`.
fn cold_day(model: &Path, out: &Path) -> serde_json::Value {
    last_json(
        &Command::new(env!("CARGO_BIN_EXE_octopus"))
            .args(["run", "--period", "1/9-1/9", "--json", "--transport", "api", "--controller", "fixed"])
            .args(["--set", "heating_setpoint=19", "--set", "cooling_setpoint=26", "--set", "window_opening=0.5"])
            .arg("--model")
            .arg(model)
            .arg("--out")
            .arg(out)
            .output()
            .expect("octopus runs"),
    )
}

/// BOPTEST's thermal and air-quality discomfort, K h and ppm h, from a
/// `steps.csv`, as a reader of it would compute them.
fn discomfort(steps_csv: &Path, occupied_c: [f64; 2], unoccupied_c: [f64; 2], co2_ppm: f64) -> (f64, f64) {
    let mut reader = csv::Reader::from_path(steps_csv).unwrap();
    let header = reader.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (time, occupied, temperature, co2) =
        (column("time_s"), column("occupied"), column("indoor_temperature"), column("co2"));
    let (mut start, mut tdis, mut idis) = (0.0, 0.0, 0.0);
    for row in reader.records() {
        let row = row.unwrap();
        let number = |i: usize| row[i].parse::<f64>().unwrap();
        let hours = (number(time) - start) / 3600.0;
        start = number(time);
        let [low, high] = if &row[occupied] == "1" { occupied_c } else { unoccupied_c };
        let t = number(temperature);
        tdis += ((low - t).max(0.0) + (t - high).max(0.0)) * hours;
        idis += (number(co2) - co2_ppm).max(0.0) * hours;
    }
    (tdis, idis)
}

#[test]
fn run_json_has_boptests_kpis_which_steps_csv_gives_back() {
    let scratch = tempfile::tempdir().unwrap();
    let office = repo().join("energyplus_models/octopus_office/octopus_office.toml");
    let run = cold_day(&office, &scratch.path().join("default"));
    let kpis = run["kpis"].as_object().unwrap_or_else(|| panic!("no kpis in {run}"));
    assert_eq!(
        kpis.keys().map(String::as_str).collect::<std::collections::BTreeSet<_>>(),
        ["cost_per_m2", "emis_kg_m2", "ener_kwh_m2", "idis_ppmh", "pele_kw_m2", "tdis_kh", "time_rat"].into(),
    );
    let kpi = |name: &str| kpis[name].as_f64().unwrap();
    // BOPTEST's bands by default: 21-24 °C occupied, 15-30 °C not, 1000 ppm.
    let (tdis, idis) = discomfort(&scratch.path().join("default/steps.csv"), [21.0, 24.0], [15.0, 30.0], 1000.0);
    assert!(tdis > 1.0, "a day at 19 °C is outside the occupied band: {tdis}");
    assert!((kpi("tdis_kh") - tdis).abs() < 1e-6, "{} against {tdis} from steps.csv", kpi("tdis_kh"));
    assert!((kpi("idis_ppmh") - idis).abs() < 1e-6);
    // The office's floor, 10 m by 10 m, from its IDF; BOPTEST's constant
    // tariff (0.2 per kWh, 0.5 kg CO2 per kWh).
    let energy = run["energy_kwh"].as_f64().unwrap();
    assert!((kpi("ener_kwh_m2") - energy / 100.0).abs() < 1e-9);
    assert!((kpi("cost_per_m2") - 0.2 * energy / 100.0).abs() < 1e-9);
    assert!((kpi("emis_kg_m2") - 0.5 * energy / 100.0).abs() < 1e-9);
    assert!(kpi("pele_kw_m2") >= energy / 24.0 / 100.0, "the peak is at least the mean");
    assert!(kpi("time_rat") > 0.0 && kpi("time_rat") < 1.0);

    // A description's own bands, floor area and tariff schedule.
    let model = scratch.path().join("office.toml");
    let description = std::fs::read_to_string(&office).unwrap().replace(
        "idf = \"octopus_office.idf\"",
        &format!("idf = {:?}\nfloor_area_m2 = 50", office.with_file_name("octopus_office.idf")),
    );
    let tables = "\n[comfort]\noccupied_c = [18, 20]\nco2_occupied_ppm = 600\n\n[tariff]\nschedule = \"tariff.csv\"\n";
    std::fs::write(&model, description + tables).unwrap();
    let hours: String = (0..24).map(|h| format!("{h},{},0.25\n", if h < 12 { 0.1 } else { 0.4 })).collect();
    std::fs::write(scratch.path().join("tariff.csv"), format!("hour,price_per_kwh,emission_kg_per_kwh\n{hours}"))
        .unwrap();
    let own = cold_day(&model, &scratch.path().join("own"));
    let own_kpi = |name: &str| own["kpis"][name].as_f64().unwrap();
    let (tdis, idis) = discomfort(&scratch.path().join("own/steps.csv"), [18.0, 20.0], [15.0, 30.0], 600.0);
    assert!((own_kpi("tdis_kh") - tdis).abs() < 1e-6 && (own_kpi("idis_ppmh") - idis).abs() < 1e-6, "{own}");
    assert_ne!(own_kpi("tdis_kh"), kpi("tdis_kh"), "the bands are the description's");
    assert!((own_kpi("ener_kwh_m2") - own["energy_kwh"].as_f64().unwrap() / 50.0).abs() < 1e-9);
    assert!((own_kpi("emis_kg_m2") - 0.25 * own_kpi("ener_kwh_m2")).abs() < 1e-9);
    let cost = own_kpi("cost_per_m2") / own_kpi("ener_kwh_m2");
    assert!(cost > 0.1 && cost < 0.4, "the price is the schedule's, hour by hour: {cost}");
}

/// Guards the multi-zone KPIs end to end: the mid-rise apartment
/// building's 23 flats and office, occupied on their own schedules, each have their `tdis` in
/// `summary.json`'s `zones`, which each room's own columns of `steps.csv`
/// give back (its temperature, its occupancy), and the run's `tdis_kh` is
/// their mean; each zone's PMV is counted over its own occupied steps, and
/// weighted by its floor area.
#[test]
fn a_multi_zone_runs_tdis_is_each_zones_from_its_own_columns_and_their_mean() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("apartments");
    let run = last_json(&run_one_day(Path::new("doe_midrise_apartment"), "api", &out));
    let zones = run["zones"].as_array().unwrap_or_else(|| panic!("no zones in {run}"));
    let names: Vec<&str> = zones.iter().map(|zone| zone["zone"].as_str().unwrap()).collect();
    assert_eq!(names.len(), 24);
    assert_eq!(names[0], "M S1 Apartment", "the first zone is the one the observation reads");
    let mut reader = csv::Reader::from_path(out.join("steps.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let column = |name: String| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name}"));
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let (mut total, mut occupancies, mut weighted) = (0.0, std::collections::BTreeSet::new(), (0.0, 0.0));
    for (zone, name) in zones.iter().zip(&names) {
        let (temperature, occupants) =
            (column(format!("indoor_temperature[{name}]")), column(format!("occupants[{name}]")));
        let (mut start, mut tdis) = (0.0, 0.0);
        occupancies.insert(rows.iter().map(|row| &row[occupants] != "0").collect::<Vec<_>>());
        for row in &rows {
            let number = |i: usize| row[i].parse::<f64>().unwrap();
            let hours = (number(0) - start) / 3600.0;
            start = number(0);
            let [low, high] = if number(occupants) > 0.0 { [21.0, 24.0] } else { [15.0, 30.0] };
            let t = number(temperature);
            tdis += ((low - t).max(0.0) + (t - high).max(0.0)) * hours;
        }
        let reported = zone["tdis_kh"].as_f64().unwrap();
        assert!((reported - tdis).abs() < 1e-6, "{name}: {reported} against {tdis} from steps.csv");
        assert!(zone["idis_ppmh"].is_null() && zone["co2"].is_null(), "{name}: the model reads no CO2");
        total += tdis;
        // The zone's PMV over its own occupied steps, outside ±0.5.
        let pmv = column(format!("pmv[{name} People]"));
        let occupied: Vec<&csv::StringRecord> = rows.iter().filter(|row| &row[occupants] != "0").collect();
        let outside = occupied.iter().filter(|row| row[pmv].parse::<f64>().unwrap().abs() > 0.5).count();
        let rate = outside as f64 / occupied.len() as f64;
        assert_eq!(zone["pmv"]["occupied_steps"].as_u64(), Some(occupied.len() as u64), "{name}");
        assert!((zone["pmv"]["violation_rate"].as_f64().unwrap() - rate).abs() < 1e-12, "{name}: {zone}");
        let area = zone["area_m2"].as_f64().unwrap();
        weighted.0 += rate * area;
        weighted.1 += area;
    }
    let by_area = run["area_weighted"]["pmv_violation_rate"].as_f64().unwrap();
    assert!((by_area - weighted.0 / weighted.1).abs() < 1e-12, "{by_area} against {}", weighted.0 / weighted.1);
    let floor = run["kpis"]["ener_kwh_m2"].as_f64().unwrap();
    let building = run["energy_kwh"].as_f64().unwrap() / floor;
    assert!(
        weighted.1 > 0.5 * building && weighted.1 < building,
        "the zones' {} m² of the {building} m² floor",
        weighted.1
    );
    assert!(occupancies.len() > 1, "the zones are occupied at different hours");
    let tdis = run["kpis"]["tdis_kh"].as_f64().unwrap();
    assert!(total > 0.0 && (tdis - total / 24.0).abs() < 1e-6, "{tdis} against the zones' mean {}", total / 24.0);
}

/// Guards per-zone illuminance: the radiant house mapped over its seven
/// daylit rooms; each room's illuminance (its daylight: the house has no
/// dimming actuator) is counted over its own occupied steps, as its own
/// `steps.csv` columns give it, and weighted by floor area.
#[test]
fn each_daylit_zone_has_its_illuminance_over_its_own_occupied_steps() {
    let scratch = tempfile::tempdir().unwrap();
    let house = repo().join("energyplus_models/radiant_house");
    let rooms = [
        "FirstFloor:LivingRoom",
        "FirstFloor:Kitchen",
        "SecondFloor:BathXBed02",
        "SecondFloor:BathXBed03",
        "SecondFloor:Bedroom01",
        "SecondFloor:Bedroom02",
        "SecondFloor:Bedroom03",
    ];
    let keys = |format: &dyn Fn(&str) -> String| {
        format!("[{}]", rooms.iter().map(|room| format!("{:?}", format(room))).collect::<Vec<_>>().join(", "))
    };
    let description = format!(
        "idf = {:?}\nweather = \"stockholm\"\n[actuators]\n\
         heating_setpoint = {{ schedule = \"Living Radiant Heating SP SCHED\", min = 15.0, max = 25.0, initial = 20.0 }}\n\
         [sensors]\n\
         indoor_temperature = {{ keys = {}, variable = \"Zone Mean Air Temperature\" }}\n\
         occupants = {{ keys = {}, variable = \"Zone People Occupant Count\" }}\n\
         daylight_illuminance = {{ keys = {}, variable = \"Daylighting Reference Point 1 Illuminance\" }}\n\
         heating_coil_energy = {{ key = \"Boiler\", variable = \"Boiler NaturalGas Energy\" }}\n",
        house.join("radiant_house.epJSON"),
        keys(&|room| room.to_owned()),
        keys(&|room| room.to_owned()),
        keys(&|room| room.to_owned()),
    );
    let model = scratch.path().join("daylit.toml");
    std::fs::write(&model, description).unwrap();
    let out = scratch.path().join("daylit");
    let run = last_json(&run_one_day(&model, "api", &out));
    let mut reader = csv::Reader::from_path(out.join("steps.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let column = |name: String| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("{name}"));
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let zones = run["zones"].as_array().unwrap();
    let (mut weighted, mut area, mut means) = (0.0, 0.0, std::collections::BTreeSet::new());
    for (zone, room) in zones.iter().zip(rooms) {
        let (daylight, occupants) =
            (column(format!("daylight_illuminance[{room}]")), column(format!("occupants[{room}]")));
        let occupied: Vec<&csv::StringRecord> = rows.iter().filter(|row| &row[occupants] != "0").collect();
        let lux: Vec<f64> = occupied.iter().map(|row| row[daylight].parse().unwrap()).collect();
        let rate = lux.iter().filter(|&&lux| !(500.0..=1000.0).contains(&lux)).count() as f64 / lux.len() as f64;
        let mean = lux.iter().sum::<f64>() / lux.len() as f64;
        let stats = &zone["illuminance"];
        assert!((stats["violation_rate"].as_f64().unwrap() - rate).abs() < 1e-12, "{room}: {stats} against {rate}");
        assert!((stats["mean"].as_f64().unwrap() - mean).abs() < 1e-9, "{room}: {stats} against {mean}");
        means.insert((mean * 1e6) as u64);
        weighted += rate * zone["area_m2"].as_f64().unwrap();
        area += zone["area_m2"].as_f64().unwrap();
    }
    assert!(means.len() > 1, "the rooms' daylight differs");
    let by_area = run["area_weighted"]["illuminance_violation_rate"].as_f64().unwrap();
    assert!((by_area - weighted / area).abs() < 1e-12, "{by_area} against {}", weighted / area);
}
