//! BOPTEST's core key performance indicators, so that a run here can be set
//! beside a BOPTEST, CityLearn or Sinergym one. The definitions are
//! BOPTEST's (Blum et al. 2021, "Building optimization testing framework
//! (BOPTEST) for simulation-based benchmarking of control strategies in
//! buildings", J. Building Performance Simulation 14(5); the project's KPI
//! documentation and `kpis/kpi_calculator.py`):
//!
//! - `tdis_kh`: thermal discomfort, the time integral of how far the zone
//!   air temperature is outside its comfort band, K·h per zone: the mean
//!   over the zones read (BOPTEST normalises its total by the number of
//!   zones), each zone's own in [`ZoneKpis`];
//! - `idis_ppmh`: indoor air quality discomfort, the integral of CO2 above
//!   its limit, ppm·h per zone, likewise;
//! - `ener_kwh_m2`: energy use per floor area;
//! - `cost_per_m2`: its cost at the tariff's price per kWh, per floor area;
//! - `emis_kg_m2`: its emissions at the tariff's kg CO2 per kWh, per floor area;
//! - `pele_kw_m2`: the peak of electric demand averaged over 15-minute
//!   clock intervals, per floor area;
//! - `time_rat`: the controller's computation time over simulated time.
//!
//! EnergyPlus reports each zone time step's mean, so each integral holds a
//! step's value over its step (BOPTEST integrates its 30-second samples by
//! trapezoids: the same integral, sampled finer). The price and emission
//! factor are constant within a step (BOPTEST's are interpolated, its issue
//! 858). `ener`, `cost`, `emis` and `pele` read the one energy the run
//! measures: all electric for the OCTOPUS office; a building that burns gas
//! (the DOE small office's furnaces) has it counted as electricity.

use chrono::{NaiveDateTime, Timelike};
use serde::{Deserialize, Serialize};

/// The seven KPIs of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Kpis {
    pub tdis_kh: f64,
    pub idis_ppmh: f64,
    pub ener_kwh_m2: f64,
    pub cost_per_m2: f64,
    pub emis_kg_m2: f64,
    pub pele_kw_m2: f64,
    pub time_rat: f64,
}

impl Kpis {
    /// The keys, in the order BOPTEST lists its core KPIs.
    pub const NAMES: [&'static str; 7] =
        ["tdis_kh", "idis_ppmh", "ener_kwh_m2", "cost_per_m2", "emis_kg_m2", "pele_kw_m2", "time_rat"];

    /// The KPIs of `steps` (in order, each ending where the next begins,
    /// the first beginning at t = 0), for a building of `site`, whose
    /// controller spent `controller_s` seconds deciding them.
    pub fn of(steps: &[KpiStep], site: &KpiSite, controller_s: f64) -> Kpis {
        let (mut energy, mut cost, mut emissions, mut simulated_s) = (0.0, 0.0, 0.0, 0.0);
        let mut peak = PeakDemand::default();
        let mut start_s = 0.0;
        for step in steps {
            let began = step.clock - chrono::Duration::milliseconds(((step.end_s - start_s) * 1000.0).round() as i64);
            let (price, factor) = site.tariff.at(began);
            energy += step.electricity_kwh;
            cost += step.electricity_kwh * price;
            emissions += step.electricity_kwh * factor;
            peak.add(start_s, step.end_s, step.electricity_kwh);
            simulated_s += step.end_s - start_s;
            start_s = step.end_s;
        }
        let zones = ZoneKpis::of(steps, &site.comfort);
        let mean = |value: fn(&ZoneKpis) -> Option<f64>| {
            let read: Vec<f64> = zones.iter().filter_map(value).collect();
            read.iter().fold(0.0, |total, zone| total + zone / read.len() as f64)
        };
        let area = site.floor_area_m2;
        Kpis {
            tdis_kh: mean(|zone| zone.tdis_kh),
            idis_ppmh: mean(|zone| zone.idis_ppmh),
            ener_kwh_m2: energy / area,
            cost_per_m2: cost / area,
            emis_kg_m2: emissions / area,
            pele_kw_m2: peak.kw() / area,
            time_rat: if simulated_s > 0.0 { controller_s / simulated_s } else { 0.0 },
        }
    }
}

/// One zone's discomfort, where its temperature or CO2 is read (`None`
/// where it is not), in the order of the steps' zones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ZoneKpis {
    /// The zone's key in the mapping (empty until named).
    pub zone: String,
    pub tdis_kh: Option<f64>,
    pub idis_ppmh: Option<f64>,
}

impl ZoneKpis {
    /// Each zone's integrals over `steps`, against `bands` by the zone's
    /// own occupancy.
    pub fn of(steps: &[KpiStep], bands: &ComfortBands) -> Vec<ZoneKpis> {
        let count = steps.first().map_or(0, |step| step.zones.len());
        let mut zones = vec![ZoneKpis { zone: String::new(), tdis_kh: None, idis_ppmh: None }; count];
        let mut start_s = 0.0;
        for step in steps {
            let hours = (step.end_s - start_s) / 3600.0;
            for (zone, reading) in zones.iter_mut().zip(&step.zones) {
                let (band, co2_limit) = if reading.occupied {
                    (bands.occupied_c, bands.co2_occupied_ppm)
                } else {
                    (bands.unoccupied_c, bands.co2_unoccupied_ppm)
                };
                if let Some(t) = reading.temperature_c {
                    let outside = ((band[0] - t).max(0.0) + (t - band[1]).max(0.0)) * hours;
                    zone.tdis_kh = Some(zone.tdis_kh.unwrap_or(0.0) + outside);
                }
                if let Some(co2) = reading.co2_ppm {
                    zone.idis_ppmh = Some(zone.idis_ppmh.unwrap_or(0.0) + (co2 - co2_limit).max(0.0) * hours);
                }
            }
            start_s = step.end_s;
        }
        zones
    }
}

/// What the KPIs read of one zone time step.
#[derive(Debug, Clone, PartialEq)]
pub struct KpiStep {
    /// The end of the step, seconds since the start of the run period.
    pub end_s: f64,
    /// The end of the step on the calendar (the tariff's price is that of
    /// the hour the step begins in).
    pub clock: NaiveDateTime,
    /// Each zone read, the same zones in every step.
    pub zones: Vec<ZoneReading>,
    pub electricity_kwh: f64,
}

/// One zone in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneReading {
    pub occupied: bool,
    pub temperature_c: Option<f64>,
    pub co2_ppm: Option<f64>,
}

/// Electric demand averaged over 15-minute intervals of the run (BOPTEST
/// resamples to 15 minutes); a step longer than an interval spreads its
/// energy evenly over the intervals it covers.
#[derive(Debug, Default)]
struct PeakDemand {
    interval: Option<u64>,
    kwh: f64,
    peak_kw: f64,
}

const INTERVAL_S: f64 = 900.0;

impl PeakDemand {
    fn add(&mut self, start_s: f64, end_s: f64, kwh: f64) {
        if end_s <= start_s {
            return;
        }
        let per_second = kwh / (end_s - start_s);
        let mut from = start_s;
        while from < end_s {
            let interval = (from / INTERVAL_S).floor() as u64;
            let until = ((interval + 1) as f64 * INTERVAL_S).min(end_s);
            if self.interval != Some(interval) {
                self.close();
                self.interval = Some(interval);
            }
            self.kwh += per_second * (until - from);
            from = until;
        }
    }

    fn close(&mut self) {
        self.peak_kw = self.peak_kw.max(self.kwh / (INTERVAL_S / 3600.0));
        self.kwh = 0.0;
    }

    fn kw(mut self) -> f64 {
        self.close();
        self.peak_kw
    }
}

/// What the KPIs need to know of a building beyond its steps.
#[derive(Debug, Clone, PartialEq)]
pub struct KpiSite {
    pub comfort: ComfortBands,
    pub tariff: Tariff,
    /// The conditioned floor area the per-m² KPIs divide by.
    pub floor_area_m2: f64,
    /// Each zone's floor area, in the mapping's zone order, where the
    /// mapping reads several zones and each is a zone of the model with a
    /// floor: the weights of the area-weighted comfort.
    pub zone_areas_m2: Option<Vec<f64>>,
}

/// The comfort bands `tdis` and `idis` measure against, for occupied and
/// unoccupied hours: a model TOML's `[comfort]`, BOPTEST's by default
/// (21–24 °C occupied, 15–30 °C unoccupied, 1000 ppm CO2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ComfortBandsForm", deny_unknown_fields)]
pub struct ComfortBands {
    occupied_c: [f64; 2],
    unoccupied_c: [f64; 2],
    co2_occupied_ppm: f64,
    co2_unoccupied_ppm: f64,
}

impl Default for ComfortBands {
    fn default() -> ComfortBands {
        ComfortBands {
            occupied_c: [21.0, 24.0],
            unoccupied_c: [15.0, 30.0],
            co2_occupied_ppm: 1000.0,
            co2_unoccupied_ppm: 1000.0,
        }
    }
}

/// Why comfort bands or a tariff cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KpiSettingError {
    #[error("[comfort] {name} must be [low, high] in °C with low below high, not {value:?}")]
    Band { name: &'static str, value: [f64; 2] },
    #[error("{name} must be {what}, not {value}")]
    Value { name: &'static str, what: &'static str, value: f64 },
    #[error("the tariff's schedule has {rows} rows: give one per hour of the day, 0 to 23, in order")]
    Schedule { rows: usize },
}

impl ComfortBands {
    pub fn new(
        occupied_c: [f64; 2],
        unoccupied_c: [f64; 2],
        co2_occupied_ppm: f64,
        co2_unoccupied_ppm: f64,
    ) -> Result<ComfortBands, KpiSettingError> {
        for (name, value) in [("occupied_c", occupied_c), ("unoccupied_c", unoccupied_c)] {
            if !(value[0].is_finite() && value[1].is_finite() && value[0] < value[1]) {
                return Err(KpiSettingError::Band { name, value });
            }
        }
        for (name, value) in [("co2_occupied_ppm", co2_occupied_ppm), ("co2_unoccupied_ppm", co2_unoccupied_ppm)] {
            positive(name, value)?;
        }
        Ok(ComfortBands { occupied_c, unoccupied_c, co2_occupied_ppm, co2_unoccupied_ppm })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ComfortBandsForm {
    occupied_c: Option<[f64; 2]>,
    unoccupied_c: Option<[f64; 2]>,
    co2_occupied_ppm: Option<f64>,
    co2_unoccupied_ppm: Option<f64>,
}

impl TryFrom<ComfortBandsForm> for ComfortBands {
    type Error = KpiSettingError;

    fn try_from(form: ComfortBandsForm) -> Result<ComfortBands, KpiSettingError> {
        let default = ComfortBands::default();
        ComfortBands::new(
            form.occupied_c.unwrap_or(default.occupied_c),
            form.unoccupied_c.unwrap_or(default.unoccupied_c),
            form.co2_occupied_ppm.unwrap_or(default.co2_occupied_ppm),
            form.co2_unoccupied_ppm.unwrap_or(default.co2_unoccupied_ppm),
        )
    }
}

fn positive(name: &'static str, value: f64) -> Result<f64, KpiSettingError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(KpiSettingError::Value { name, what: "a positive number", value })
    }
}

fn not_negative(name: &'static str, value: f64) -> Result<f64, KpiSettingError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(KpiSettingError::Value { name, what: "a number of at least 0", value })
    }
}

/// The price and the emission factor of a kWh: constant, or one pair per
/// hour of the day (a day/night tariff). BOPTEST's defaults: 0.2 per kWh,
/// 0.5 kg CO2 per kWh (`data/data_generator.py`).
#[derive(Debug, Clone, PartialEq)]
pub struct Tariff {
    /// (price per kWh, kg CO2 per kWh) for each hour of the day, or one
    /// pair for all.
    hours: Vec<(f64, f64)>,
}

impl Default for Tariff {
    fn default() -> Tariff {
        Tariff { hours: vec![(Tariff::BOPTEST_PRICE_PER_KWH, Tariff::BOPTEST_EMISSION_KG_PER_KWH)] }
    }
}

impl Tariff {
    /// BOPTEST's constant electricity price, per kWh.
    pub const BOPTEST_PRICE_PER_KWH: f64 = 0.2;
    /// BOPTEST's electricity emission factor, kg CO2 per kWh.
    pub const BOPTEST_EMISSION_KG_PER_KWH: f64 = 0.5;

    pub fn constant(price_per_kwh: f64, emission_kg_per_kwh: f64) -> Result<Tariff, KpiSettingError> {
        Ok(Tariff {
            hours: vec![(
                not_negative("price_per_kwh", price_per_kwh)?,
                not_negative("emission_kg_per_kwh", emission_kg_per_kwh)?,
            )],
        })
    }

    /// One (price, emission factor) per hour of the day, midnight first.
    pub fn hourly(hours: Vec<(f64, f64)>) -> Result<Tariff, KpiSettingError> {
        if hours.len() != 24 {
            return Err(KpiSettingError::Schedule { rows: hours.len() });
        }
        for &(price, factor) in &hours {
            not_negative("price_per_kwh", price)?;
            not_negative("emission_kg_per_kwh", factor)?;
        }
        Ok(Tariff { hours })
    }

    /// The price and emission factor at `at`.
    pub fn at(&self, at: NaiveDateTime) -> (f64, f64) {
        match self.hours.as_slice() {
            [all] => *all,
            hours => hours[at.hour() as usize % hours.len()],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic `steps.csv`'s columns, as the run writes them: the end
    /// of each step, its clock, occupancy, zone air temperature, CO2 and
    /// energy.
    const STEPS: &str = "\
time_s,datetime,occupied,indoor_temperature,co2,energy_kwh
900,2017-01-02 07:15:00,0,14.0,500,0.5
1800,2017-01-02 07:30:00,0,31.0,1200,0.25
2700,2017-01-02 07:45:00,1,20.0,1100,1.0
3600,2017-01-02 08:00:00,1,25.5,900,2.0
5400,2017-01-02 08:30:00,1,22.0,1300,1.5
";

    fn steps(text: &str) -> Vec<KpiStep> {
        text.lines()
            .skip(1)
            .map(|line| {
                let f: Vec<&str> = line.split(',').collect();
                KpiStep {
                    end_s: f[0].parse().unwrap(),
                    clock: NaiveDateTime::parse_from_str(f[1], "%Y-%m-%d %H:%M:%S").unwrap(),
                    zones: vec![ZoneReading {
                        occupied: f[2] == "1",
                        temperature_c: Some(f[3].parse().unwrap()),
                        co2_ppm: Some(f[4].parse().unwrap()),
                    }],
                    electricity_kwh: f[5].parse().unwrap(),
                }
            })
            .collect()
    }

    fn site(tariff: Tariff) -> KpiSite {
        KpiSite { comfort: ComfortBands::default(), tariff, floor_area_m2: 10.0, zone_areas_m2: None }
    }

    #[test]
    fn each_kpi_is_what_the_hand_computation_gives() {
        let steps = steps(STEPS);
        // Hand-computed, step by step (hours 0.25, 0.25, 0.25, 0.25, 0.5):
        // tdis: unoccupied 14 < 15 by 1 K; 31 > 30 by 1 K; occupied 20 < 21 by
        //   1 K; 25.5 > 24 by 1.5 K; 22 inside: (1 + 1 + 1 + 1.5) * 0.25 = 1.125 K h.
        // idis: 1200 - 1000 = 200, 1100 - 1000 = 100, 1300 - 1000 = 300 for
        //   0.5 h: (200 + 100) * 0.25 + 300 * 0.5 = 225 ppm h.
        // energy 5.25 kWh over 10 m2; peak: 2.0 kWh in the 4th quarter hour = 8 kW;
        //   the last step's 1.5 kWh over two intervals is 3 kW in each.
        let table: [(&str, Tariff, f64, [f64; 7]); 2] = [
            ("constant", Tariff::default(), 27.0, [1.125, 225.0, 0.525, 0.105, 0.2625, 0.8, 27.0 / 5400.0]),
            (
                // Day price 0.3 from 08:00, 0.1 before: the step ending at
                // 08:00 began at 07:45, a night step; only the last is a day step.
                "day and night",
                Tariff::hourly((0..24).map(|h| if (8..17).contains(&h) { (0.3, 0.4) } else { (0.1, 0.6) }).collect())
                    .unwrap(),
                0.0,
                [1.125, 225.0, 0.525, (3.75 * 0.1 + 1.5 * 0.3) / 10.0, (3.75 * 0.6 + 1.5 * 0.4) / 10.0, 0.8, 0.0],
            ),
        ];
        for (label, tariff, controller_s, expected) in table {
            let kpis = Kpis::of(&steps, &site(tariff), controller_s);
            let got = [
                kpis.tdis_kh,
                kpis.idis_ppmh,
                kpis.ener_kwh_m2,
                kpis.cost_per_m2,
                kpis.emis_kg_m2,
                kpis.pele_kw_m2,
                kpis.time_rat,
            ];
            for ((name, got), want) in Kpis::NAMES.iter().zip(got).zip(expected) {
                assert!((got - want).abs() < 1e-12, "{label}: {name} is {got}, by hand {want}");
            }
        }
    }

    /// Guards the multi-zone KPIs: each zone's integral by its own
    /// occupancy, the run's the mean over the zones that read a value
    /// (BOPTEST's normalisation by the number of zones).
    #[test]
    fn each_zone_is_integrated_on_its_own_and_the_run_takes_their_mean() {
        let clock = NaiveDateTime::parse_from_str("2017-01-02 08:00:00", "%Y-%m-%d %H:%M:%S").unwrap();
        let zone = |occupied, temperature_c, co2_ppm| ZoneReading { occupied, temperature_c, co2_ppm };
        // Two half-hour steps. Zone A occupied at 20 °C then 25 °C: 1 K and
        // 1 K outside 21–24 for 0.5 h each, 1.0 K h; CO2 1200 then 900 ppm:
        // 100 ppm h. Zone B empty at 14 °C then 16 °C: 1 K outside 15–30 for
        // 0.5 h, 0.5 K h; no CO2 read. Zone C: no temperature, CO2 1100
        // ppm while empty then 1000 occupied: 50 ppm h.
        let steps = [1800.0, 3600.0].map(|end_s| KpiStep {
            end_s,
            clock,
            zones: if end_s < 3000.0 {
                vec![
                    zone(true, Some(20.0), Some(1200.0)),
                    zone(false, Some(14.0), None),
                    zone(false, None, Some(1100.0)),
                ]
            } else {
                vec![zone(true, Some(25.0), Some(900.0)), zone(false, Some(16.0), None), zone(true, None, Some(1000.0))]
            },
            electricity_kwh: 1.0,
        });
        let zones = ZoneKpis::of(&steps, &ComfortBands::default());
        let read: Vec<_> = zones.iter().map(|z| (z.tdis_kh, z.idis_ppmh)).collect();
        assert_eq!(read, [(Some(1.0), Some(100.0)), (Some(0.5), None), (None, Some(50.0))]);
        let kpis = Kpis::of(&steps, &site(Tariff::default()), 0.0);
        assert_eq!((kpis.tdis_kh, kpis.idis_ppmh), ((1.0 + 0.5) / 2.0, (100.0 + 50.0) / 2.0));
        let one_zone: Vec<KpiStep> =
            steps.iter().map(|step| KpiStep { zones: step.zones[..1].to_vec(), ..step.clone() }).collect();
        let alone = Kpis::of(&one_zone, &site(Tariff::default()), 0.0);
        assert_eq!((alone.tdis_kh, alone.idis_ppmh), (1.0, 100.0), "one zone's KPIs are its own");
    }

    #[test]
    fn a_step_longer_than_fifteen_minutes_spreads_its_demand() {
        // An hourly time step: 4 kWh in one hour is 4 kW in each quarter.
        let clock = NaiveDateTime::parse_from_str("2017-01-02 01:00:00", "%Y-%m-%d %H:%M:%S").unwrap();
        let step = KpiStep {
            end_s: 3600.0,
            clock,
            zones: vec![ZoneReading { occupied: false, temperature_c: None, co2_ppm: None }],
            electricity_kwh: 4.0,
        };
        let kpis = Kpis::of(&[step], &site(Tariff::default()), 0.0);
        assert!((kpis.pele_kw_m2 - 0.4).abs() < 1e-12, "{kpis:?}");
        assert_eq!((kpis.tdis_kh, kpis.idis_ppmh), (0.0, 0.0));
    }

    #[test]
    fn comfort_bands_and_tariffs_are_checked_when_made() {
        let bands: ComfortBands = toml::from_str("occupied_c = [20, 25]").unwrap();
        assert_eq!(bands, ComfortBands::new([20.0, 25.0], [15.0, 30.0], 1000.0, 1000.0).unwrap());
        for (text, error) in [
            (
                "occupied_c = [25, 20]",
                "[comfort] occupied_c must be [low, high] in °C with low below high, not [25.0, 20.0]",
            ),
            ("co2_occupied_ppm = 0", "co2_occupied_ppm must be a positive number, not 0"),
            ("co2_ppm = 900", "unknown field `co2_ppm`"),
        ] {
            let message = toml::from_str::<ComfortBands>(text).unwrap_err().to_string();
            assert!(message.contains(error), "{text}: {message}");
        }
        assert_eq!(
            Tariff::constant(-0.1, 0.5).unwrap_err().to_string(),
            "price_per_kwh must be a number of at least 0, not -0.1"
        );
        assert_eq!(
            Tariff::hourly(vec![(0.1, 0.5); 23]).unwrap_err().to_string(),
            "the tariff's schedule has 23 rows: give one per hour of the day, 0 to 23, in order"
        );
    }
}
