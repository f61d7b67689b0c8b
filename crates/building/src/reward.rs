//! The reward the agent learns from and the comfort and energy measures the
//! paper reports.
//!
//! Reward (OCTOPUS paper, Eq. for R):
//!
//! ```text
//! R = −[ρ1·Norm(E) + ρ2·Norm(Tc) + ρ3·Norm(Vc) + ρ4·Norm(Ic)]
//! ```
//!
//! - E: heating coil + cooling coil + fan + lights energy in the step, kWh.
//! - Tc = |PMV| − P when |PMV| > P, else 0 (P = 0.5).
//! - Vc: how far the illuminance is outside [500, 1000] lux, else 0.
//! - Ic: how far the CO2 concentration is outside [400, 1000] ppm, else 0.
//!
//! The paper's piecewise formulas carry sign typos; each penalty here is the
//! distance outside its range, never negative. Norm(x) = min(x / x_max, 1).
//! Comfort terms count only in occupied steps (someone is in the zone);
//! energy counts in every step.
//!
//! Octopus adds one optional term the paper has not: a fixed penalty κ_i
//! for each occupied step whose comfort term i is outside its range,
//! `R −= Σ κ_i·[x_i > 0]`. The paper's terms grow with the distance
//! outside the band, so a step just past the edge costs almost nothing
//! and an agent learns to sit there; the comfort the paper reports is the
//! share of such steps. κ = 0 (the default) is the paper's reward.

use crate::kpi::Kpis;
use crate::roles::Sensor;

/// Comfort ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComfortRanges {
    /// |PMV| ≤ this is comfortable.
    pub pmv: f64,
    pub illuminance_lux: (f64, f64),
    pub co2_ppm: (f64, f64),
}

impl Default for ComfortRanges {
    fn default() -> ComfortRanges {
        ComfortRanges { pmv: 0.5, illuminance_lux: (500.0, 1000.0), co2_ppm: (400.0, 1000.0) }
    }
}

/// The reward's weights and normalisation bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardConfig {
    /// ρ1..ρ4 for energy, thermal, visual and air-quality terms; the paper's
    /// chosen row is (2, 3, 1, 1).
    pub weights: [f64; 4],
    pub ranges: ComfortRanges,
    /// Norm's x_max for E (kWh per step), Tc, Vc (lux) and Ic (ppm).
    pub scale: [f64; 4],
    /// κ for Tc, Vc and Ic: the penalty of an occupied step outside the
    /// range, on top of its distance term; 0 is the paper's reward.
    pub violation_penalty: [f64; 3],
}

impl Default for RewardConfig {
    fn default() -> RewardConfig {
        RewardConfig {
            weights: [2.0, 3.0, 1.0, 1.0],
            ranges: ComfortRanges::default(),
            scale: [5.0, 2.5, 500.0, 1000.0],
            violation_penalty: [0.0; 3],
        }
    }
}

/// How much illuminance the lights add at full output, at the desk.
pub const DEFAULT_DESIGN_ILLUMINANCE_LUX: f64 = 500.0;

/// What one zone time step measured, as the metrics need it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepMeasures {
    pub occupied: bool,
    pub pmv: Option<f64>,
    /// Daylight at the reference point plus the lights' contribution.
    pub illuminance: Option<f64>,
    pub co2: Option<f64>,
    /// The heating coil, cooling coil and fan together, summed in joules
    /// before the conversion (as the reward's energy term has always read it).
    pub hvac_kwh: f64,
    pub lights_kwh: f64,
    /// HVAC's parts, each converted on its own: they add up to `hvac_kwh`
    /// to rounding, not bit for bit.
    pub heating_kwh: f64,
    pub cooling_kwh: f64,
    pub fans_kwh: f64,
}

impl StepMeasures {
    pub fn energy_kwh(&self) -> f64 {
        self.hvac_kwh + self.lights_kwh
    }
}

/// One step's reward and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RewardTerms {
    pub energy_kwh: f64,
    /// Tc, Vc and Ic; 0 when the zone is empty.
    pub thermal: f64,
    pub visual: f64,
    pub air: f64,
    pub reward: f64,
}

/// The distance of `value` outside `[low, high]`.
pub fn outside(value: f64, (low, high): (f64, f64)) -> f64 {
    if value < low {
        low - value
    } else if value > high {
        value - high
    } else {
        0.0
    }
}

impl RewardConfig {
    pub fn terms(&self, step: &StepMeasures) -> RewardTerms {
        let ranges = &self.ranges;
        let comfort = |value: Option<f64>, penalty: &dyn Fn(f64) -> f64| match value {
            Some(v) if step.occupied => penalty(v),
            _ => 0.0,
        };
        let thermal = comfort(step.pmv, &|pmv| (pmv.abs() - ranges.pmv).max(0.0));
        let visual = comfort(step.illuminance, &|lux| outside(lux, ranges.illuminance_lux));
        let air = comfort(step.co2, &|ppm| outside(ppm, ranges.co2_ppm));
        let energy_kwh = step.energy_kwh();
        let norm = |x: f64, scale: f64| (x / scale).min(1.0);
        let [w1, w2, w3, w4] = self.weights;
        let [s1, s2, s3, s4] = self.scale;
        let violations: f64 = [thermal, visual, air]
            .iter()
            .zip(self.violation_penalty)
            .map(|(&term, penalty)| if term > 0.0 { penalty } else { 0.0 })
            .sum();
        let reward = -(w1 * norm(energy_kwh, s1)
            + w2 * norm(thermal, s2)
            + w3 * norm(visual, s3)
            + w4 * norm(air, s4)
            + violations);
        RewardTerms { energy_kwh, thermal, visual, air, reward }
    }
}

/// Mean, standard deviation and the share of steps outside the range.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ComfortStats {
    pub mean: f64,
    pub std: f64,
    pub violation_rate: f64,
    pub steps: u64,
}

/// The paper's table row, accumulated step by step.
#[derive(Debug, Clone, Default)]
pub struct Metrics {
    ranges: ComfortRanges,
    steps: u64,
    occupied_steps: u64,
    hvac_kwh: f64,
    lights_kwh: f64,
    heating_kwh: f64,
    cooling_kwh: f64,
    fans_kwh: f64,
    pmv: Accumulator,
    illuminance: Accumulator,
    co2: Accumulator,
    reward: f64,
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Accumulator {
    n: u64,
    sum: f64,
    sum_sq: f64,
    violations: u64,
}

impl Accumulator {
    pub(crate) fn add(&mut self, value: f64, violated: bool) {
        self.n += 1;
        self.sum += value;
        self.sum_sq += value * value;
        self.violations += u64::from(violated);
    }

    pub(crate) fn stats(&self) -> ComfortStats {
        if self.n == 0 {
            return ComfortStats::default();
        }
        let n = self.n as f64;
        let mean = self.sum / n;
        let variance = (self.sum_sq / n - mean * mean).max(0.0);
        ComfortStats { mean, std: variance.sqrt(), violation_rate: self.violations as f64 / n, steps: self.n }
    }
}

/// The summary of a run: the paper's table row.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Summary {
    pub steps: u64,
    pub occupied_steps: u64,
    pub energy_kwh: f64,
    pub hvac_kwh: f64,
    pub lights_kwh: f64,
    /// Where the HVAC's energy went: heating coil, cooling coil, fans.
    pub heating_kwh: f64,
    pub cooling_kwh: f64,
    pub fans_kwh: f64,
    pub pmv: ComfortStats,
    pub illuminance: ComfortStats,
    pub co2: ComfortStats,
    pub total_reward: f64,
    /// Steps the rule-based policy answered because the run's own failed
    /// (an error, a non-finite action, a panic).
    pub fallback_steps: u64,
    /// BOPTEST's KPIs, where the run's steps are known (a building
    /// controller's summary; metrics alone do not keep them).
    pub kpis: Option<Kpis>,
    /// Each zone's comfort and discomfort, where the mapping reads several
    /// zones (the KPIs' are their means); empty for one zone.
    pub zones: Vec<ZoneSummary>,
    /// The zones' comfort weighted by their floor areas, where every zone
    /// has one.
    pub area_weighted: Option<AreaWeighted>,
}

/// One zone of a multi-zone run.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneSummary {
    pub kpis: crate::kpi::ZoneKpis,
    pub area_m2: Option<f64>,
    /// Over the zone's own occupied steps, where the zone's PMV, daylight or
    /// CO2 is read.
    pub pmv: Option<ComfortStats>,
    pub illuminance: Option<ComfortStats>,
    pub co2: Option<ComfortStats>,
}

/// The zones' comfort, each zone weighing its floor area: violation
/// rates, and BOPTEST's discomfort, over the zones that read each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaWeighted {
    pub tdis_kh: Option<f64>,
    pub pmv_violation_rate: Option<f64>,
    pub illuminance_violation_rate: Option<f64>,
    pub co2_violation_rate: Option<f64>,
}

impl AreaWeighted {
    /// `zones` weighted by their areas; None where a zone has no area.
    pub fn of(zones: &[ZoneSummary]) -> Option<AreaWeighted> {
        let areas: Vec<f64> = zones.iter().map(|zone| zone.area_m2).collect::<Option<_>>()?;
        let weighted = |value: &dyn Fn(&ZoneSummary) -> Option<f64>| {
            let (mut total, mut area) = (0.0, 0.0);
            for (zone, a) in zones.iter().zip(&areas) {
                if let Some(v) = value(zone) {
                    total += v * a;
                    area += a;
                }
            }
            (area > 0.0).then(|| total / area)
        };
        Some(AreaWeighted {
            tdis_kh: weighted(&|zone| zone.kpis.tdis_kh),
            pmv_violation_rate: weighted(&|zone| zone.pmv.map(|stats| stats.violation_rate)),
            illuminance_violation_rate: weighted(&|zone| zone.illuminance.map(|stats| stats.violation_rate)),
            co2_violation_rate: weighted(&|zone| zone.co2.map(|stats| stats.violation_rate)),
        })
    }
}

impl Metrics {
    pub fn new(ranges: ComfortRanges) -> Metrics {
        Metrics { ranges, ..Metrics::default() }
    }

    /// Adds one zone time step (never the warm-up exchange at t = 0).
    pub fn add(&mut self, step: &StepMeasures, terms: &RewardTerms) {
        self.steps += 1;
        self.hvac_kwh += step.hvac_kwh;
        self.lights_kwh += step.lights_kwh;
        self.heating_kwh += step.heating_kwh;
        self.cooling_kwh += step.cooling_kwh;
        self.fans_kwh += step.fans_kwh;
        self.reward += terms.reward;
        if !step.occupied {
            return;
        }
        self.occupied_steps += 1;
        let ranges = self.ranges;
        if let Some(pmv) = step.pmv {
            self.pmv.add(pmv, pmv.abs() > ranges.pmv);
        }
        if let Some(lux) = step.illuminance {
            self.illuminance.add(lux, outside(lux, ranges.illuminance_lux) > 0.0);
        }
        if let Some(ppm) = step.co2 {
            self.co2.add(ppm, outside(ppm, ranges.co2_ppm) > 0.0);
        }
    }

    pub fn summary(&self) -> Summary {
        Summary {
            steps: self.steps,
            occupied_steps: self.occupied_steps,
            energy_kwh: self.hvac_kwh + self.lights_kwh,
            hvac_kwh: self.hvac_kwh,
            lights_kwh: self.lights_kwh,
            heating_kwh: self.heating_kwh,
            cooling_kwh: self.cooling_kwh,
            fans_kwh: self.fans_kwh,
            pmv: self.pmv.stats(),
            illuminance: self.illuminance.stats(),
            co2: self.co2.stats(),
            total_reward: self.reward,
            fallback_steps: 0,
            kpis: None,
            zones: Vec::new(),
            area_weighted: None,
        }
    }
}

/// Joules to kilowatt-hours.
pub fn kwh(joules: f64) -> f64 {
    joules / 3.6e6
}

/// The sensors the reward and the metrics read.
pub const MEASURED: [(Sensor, &str); 3] = [
    (Sensor::Occupants, "decides which steps count for comfort"),
    (Sensor::HeatingCoilEnergy, "is part of the energy term"),
    (Sensor::LightsEnergy, "is part of the energy term"),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Guards the area weighting of multi-zone comfort: each zone weighs its
    /// floor, over the zones that read a measure; a zone without an area
    /// leaves the building without area weights.
    #[test]
    fn zones_weigh_their_floor_areas() {
        let zone = |area_m2, tdis_kh, pmv_rate: Option<f64>| ZoneSummary {
            kpis: crate::kpi::ZoneKpis { zone: String::new(), tdis_kh, idis_ppmh: None },
            area_m2,
            pmv: pmv_rate.map(|violation_rate| ComfortStats { violation_rate, ..ComfortStats::default() }),
            illuminance: None,
            co2: None,
        };
        let weighted =
            AreaWeighted::of(&[zone(Some(30.0), Some(2.0), Some(0.5)), zone(Some(10.0), Some(6.0), None)]).unwrap();
        assert_eq!(weighted.tdis_kh, Some((2.0 * 30.0 + 6.0 * 10.0) / 40.0));
        assert_eq!(weighted.pmv_violation_rate, Some(0.5), "only the zone that reads PMV");
        assert_eq!((weighted.illuminance_violation_rate, weighted.co2_violation_rate), (None, None));
        assert_eq!(AreaWeighted::of(&[zone(Some(30.0), Some(2.0), None), zone(None, Some(6.0), None)]), None);
    }

    fn step(occupied: bool, pmv: f64, lux: f64, ppm: f64, hvac_kwh: f64, lights_kwh: f64) -> StepMeasures {
        StepMeasures {
            occupied,
            pmv: Some(pmv),
            illuminance: Some(lux),
            co2: Some(ppm),
            hvac_kwh,
            lights_kwh,
            heating_kwh: hvac_kwh,
            ..StepMeasures::default()
        }
    }

    #[test]
    fn penalties_are_distances_outside_the_ranges() {
        let config = RewardConfig::default();
        // (step, thermal, visual, air, reward) worked out by hand with
        // weights (2, 3, 1, 1) and scales (5 kWh, 2.5, 500 lux, 1000 ppm).
        let cases = [
            (step(true, 0.3, 700.0, 800.0, 0.5, 0.25), 0.0, 0.0, 0.0, -(2.0 * 0.75 / 5.0)),
            (step(true, -1.5, 300.0, 1250.0, 1.0, 0.0), 1.0, 200.0, 250.0, -(2.0 * 0.2 + 3.0 * 0.4 + 0.4 + 0.25)),
            (step(true, 0.9, 1100.0, 350.0, 0.0, 0.0), 0.4, 100.0, 50.0, -(3.0 * 0.16 + 0.2 + 0.05)),
            // Nobody in: comfort does not count, energy does.
            (step(false, -2.0, 0.0, 2000.0, 2.5, 0.0), 0.0, 0.0, 0.0, -(2.0 * 0.5)),
            // Norm saturates at 1.
            (step(true, 5.0, 0.0, 400.0, 50.0, 0.0), 4.5, 500.0, 0.0, -(2.0 + 3.0 + 1.0)),
        ];
        for (step, thermal, visual, air, reward) in cases {
            let terms = config.terms(&step);
            assert!((terms.thermal - thermal).abs() < 1e-12, "{step:?}: {terms:?}");
            assert!((terms.visual - visual).abs() < 1e-12, "{step:?}: {terms:?}");
            assert!((terms.air - air).abs() < 1e-12, "{step:?}: {terms:?}");
            assert!((terms.reward - reward).abs() < 1e-12, "{step:?}: {} vs {reward}", terms.reward);
        }
    }

    #[test]
    fn each_occupied_step_outside_a_range_pays_its_violation_penalty() {
        let config = RewardConfig { violation_penalty: [1.0, 0.5, 0.25], ..RewardConfig::default() };
        let paper = RewardConfig::default();
        // (step, the penalties it pays on top of the paper's reward)
        let cases = [
            (step(true, 0.5, 500.0, 1000.0, 0.5, 0.0), 0.0),
            (step(true, 0.51, 700.0, 800.0, 0.5, 0.0), 1.0),
            (step(true, -0.2, 499.0, 800.0, 0.5, 0.0), 0.5),
            (step(true, -0.9, 1200.0, 1001.0, 0.5, 0.0), 1.75),
            // Nobody in: no comfort term, so no penalty either.
            (step(false, -2.0, 0.0, 2000.0, 0.5, 0.0), 0.0),
        ];
        for (step, penalties) in cases {
            let extra = paper.terms(&step).reward - config.terms(&step).reward;
            assert!((extra - penalties).abs() < 1e-12, "{step:?}: {extra} vs {penalties}");
        }
    }

    #[test]
    fn comfort_statistics_count_occupied_steps_only_and_energy_every_step() {
        let config = RewardConfig::default();
        let mut metrics = Metrics::new(ComfortRanges::default());
        let steps = [
            step(true, 0.2, 600.0, 500.0, 1.0, 0.5),
            step(true, -0.8, 400.0, 1200.0, 2.0, 0.5),
            step(false, -3.0, 0.0, 5000.0, 3.0, 0.0),
            step(true, 0.6, 800.0, 700.0, 0.0, 0.5),
        ];
        for s in &steps {
            metrics.add(s, &config.terms(s));
        }
        let summary = metrics.summary();
        assert_eq!((summary.steps, summary.occupied_steps), (4, 3));
        assert!((summary.energy_kwh - 7.5).abs() < 1e-12);
        assert!((summary.hvac_kwh - 6.0).abs() < 1e-12);
        assert!((summary.lights_kwh - 1.5).abs() < 1e-12);
        // PMV over the occupied steps: 0.2, -0.8, 0.6.
        assert!((summary.pmv.mean - 0.0).abs() < 1e-12);
        let std = ((0.04 + 0.64 + 0.36) / 3.0_f64).sqrt();
        assert!((summary.pmv.std - std).abs() < 1e-12);
        assert!((summary.pmv.violation_rate - 2.0 / 3.0).abs() < 1e-12);
        assert!((summary.illuminance.mean - 600.0).abs() < 1e-12);
        assert!((summary.illuminance.violation_rate - 1.0 / 3.0).abs() < 1e-12);
        assert!((summary.co2.violation_rate - 1.0 / 3.0).abs() < 1e-12);
    }
}
