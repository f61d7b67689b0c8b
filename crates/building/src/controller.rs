//! The adapter between the server's wire-level [`Controller`] and a
//! building-level [`Policy`]: it reads the exchange by role, scores the step
//! that just ended, asks the policy, and writes the inputs in wire order.

use chrono::{Duration, NaiveDateTime};
use octopus_control::{ControlError, Controller, Layout, SessionEnd, Step};

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use crate::kpi::{KpiSite, KpiStep, Kpis, ZoneKpis, ZoneReading};
use crate::observation::Observation;
use crate::policy::{Context, Policy, RuleBased};
use crate::reward::{kwh, Metrics, RewardConfig, RewardTerms, StepMeasures, Summary};
use crate::reward::{outside, Accumulator, AreaWeighted, ComfortStats, ZoneSummary};
use crate::roles::{Actuator, RoleMap, Sensor};

/// What a building controller needs to know of the building and the run.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildingSetup {
    pub roles: RoleMap,
    pub reward: RewardConfig,
    /// Illuminance the lights add at the desk at full output, lux.
    pub design_illuminance_lux: f64,
    /// The wall-clock start of the run period (t = 0).
    pub start: NaiveDateTime,
    /// What the run's KPIs measure against.
    pub kpi_site: KpiSite,
}

/// One zone time step, as the per-step CSV shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// The end of the step, seconds since the start of the run period.
    pub time: f64,
    pub clock: NaiveDateTime,
    /// What EnergyPlus reported, in wire order.
    pub outputs: Vec<f64>,
    /// The inputs in effect during the step, in wire order.
    pub applied: Vec<f64>,
    pub measures: StepMeasures,
    pub terms: RewardTerms,
}

/// A [`Controller`] that drives a building through a [`Policy`] and keeps
/// the run's metrics and per-step records.
#[derive(Debug)]
pub struct BuildingController<P> {
    setup: BuildingSetup,
    pub policy: P,
    applied: Vec<f64>,
    metrics: Metrics,
    records: Vec<StepRecord>,
    /// Answers a step the policy fails (None: a failure ends the run).
    fallback: Option<RuleBased>,
    fallback_steps: u64,
    /// Seconds the policy (or its fallback) took to choose, for `time_rat`.
    choosing_s: f64,
}

impl<P: Policy> BuildingController<P> {
    /// A controller whose failing steps the rule-based policy answers.
    pub fn new(setup: BuildingSetup, policy: P) -> BuildingController<P> {
        let applied = setup.roles.actuators.iter().map(|a| a.initial).collect();
        let metrics = Metrics::new(setup.reward.ranges);
        BuildingController {
            setup,
            policy,
            applied,
            metrics,
            records: Vec::new(),
            fallback: Some(RuleBased::default()),
            fallback_steps: 0,
            choosing_s: 0.0,
        }
    }

    /// Makes a failure of the policy end the run (`--fallback none`)
    /// instead of being answered by the rule-based policy.
    pub fn without_fallback(mut self) -> BuildingController<P> {
        self.fallback = None;
        self
    }

    pub fn summary(&self) -> Summary {
        let steps = self.kpi_steps();
        let kpis = Some(Kpis::of(&steps, &self.setup.kpi_site, self.choosing_s));
        let zone_kpis = ZoneKpis::of(&steps, &self.setup.kpi_site.comfort);
        if zone_kpis.len() < 2 {
            // One zone is the run's KPIs and metrics already.
            return Summary { fallback_steps: self.fallback_steps, kpis, ..self.metrics.summary() };
        }
        let names = self.setup.roles.zones();
        let areas = self.setup.kpi_site.zone_areas_m2.as_ref();
        let zones: Vec<ZoneSummary> = zone_kpis
            .into_iter()
            .enumerate()
            .map(|(zone, mut kpis)| {
                kpis.zone = names.get(zone).map(|name| (*name).to_owned()).unwrap_or_default();
                let ZoneComfort { pmv, illuminance, co2 } = self.zone_comfort(zone);
                ZoneSummary { kpis, area_m2: areas.and_then(|areas| areas.get(zone).copied()), pmv, illuminance, co2 }
            })
            .collect();
        Summary {
            fallback_steps: self.fallback_steps,
            kpis,
            area_weighted: AreaWeighted::of(&zones),
            zones,
            ..self.metrics.summary()
        }
    }

    /// A zone's PMV, illuminance and CO2 over its own occupied steps, where
    /// it reads them. Its illuminance is its own daylight plus the lights'
    /// share at the building's one dimming level, as the first zone's is.
    fn zone_comfort(&self, zone: usize) -> ZoneComfort {
        let ranges = self.setup.reward.ranges;
        let roles = &self.setup.roles;
        let (pmv, daylight, co2) = (
            self.in_zone(Sensor::Pmv, zone),
            self.in_zone(Sensor::DaylightIlluminance, zone),
            self.in_zone(Sensor::Co2, zone),
        );
        let (dimming_input, dimming_sensor) =
            (roles.actuator_index(Actuator::Dimming), roles.sensor_index(Sensor::Dimming));
        let occupants: Vec<usize> = roles.sensor_indices(Sensor::Occupants).collect();
        let mut stats = [Accumulator::default(); 3];
        for record in &self.records {
            if !Self::occupied_in(&occupants, record, zone) {
                continue;
            }
            if let Some(i) = pmv {
                let value = record.outputs[i];
                stats[0].add(value, value.abs() > ranges.pmv);
            }
            if let Some(i) = daylight {
                let dimming = dimming_input
                    .map(|input| record.applied[input])
                    .or_else(|| dimming_sensor.map(|sensor| record.outputs[sensor]))
                    .unwrap_or(0.0);
                let lux = record.outputs[i] + dimming * self.setup.design_illuminance_lux;
                stats[1].add(lux, outside(lux, ranges.illuminance_lux) > 0.0);
            }
            if let Some(i) = co2 {
                let value = record.outputs[i];
                stats[2].add(value, outside(value, ranges.co2_ppm) > 0.0);
            }
        }
        let read = |wire: Option<usize>, stats: &Accumulator| wire.map(|_| stats.stats());
        ZoneComfort { pmv: read(pmv, &stats[0]), illuminance: read(daylight, &stats[1]), co2: read(co2, &stats[2]) }
    }

    /// The wire that reads `role` in `zone`: the zone's own, or the only
    /// one for the first zone.
    fn in_zone(&self, role: Sensor, zone: usize) -> Option<usize> {
        let wires: Vec<usize> = self.setup.roles.sensor_indices(role).collect();
        match wires.len() {
            1 if zone == 0 => Some(wires[0]),
            n if n > 1 => wires.get(zone).copied(),
            _ => None,
        }
    }

    /// Whether someone is in `zone` during the step of `record`: its own
    /// occupant count (`occupants`, the occupancy wires), or the first
    /// zone's where occupancy names one.
    fn occupied_in(occupants: &[usize], record: &StepRecord, zone: usize) -> bool {
        match occupants.len() {
            n if n > 1 => record.outputs[occupants[zone]] > 0.0,
            _ => record.measures.occupied,
        }
    }

    /// BOPTEST's KPIs of the steps so far.
    pub fn kpis(&self) -> Kpis {
        Kpis::of(&self.kpi_steps(), &self.setup.kpi_site, self.choosing_s)
    }

    /// What the KPIs read of each step: every zone the mapping reads. A
    /// zonal role mapped in one zone only reads there; occupancy mapped in
    /// one zone stands for every zone.
    fn kpi_steps(&self) -> Vec<KpiStep> {
        let roles = &self.setup.roles;
        let zones = roles.zones().len().max(1);
        let occupants: Vec<usize> = roles.sensor_indices(Sensor::Occupants).collect();
        let (temperature, co2): (Vec<_>, Vec<_>) = (0..zones)
            .map(|zone| (self.in_zone(Sensor::IndoorTemperature, zone), self.in_zone(Sensor::Co2, zone)))
            .unzip();
        self.records
            .iter()
            .map(|record| KpiStep {
                end_s: record.time,
                clock: record.clock,
                zones: (0..zones)
                    .map(|zone| ZoneReading {
                        occupied: Self::occupied_in(&occupants, record, zone),
                        temperature_c: temperature[zone].map(|i| record.outputs[i]),
                        co2_ppm: if zone == 0 { record.measures.co2 } else { co2[zone].map(|i| record.outputs[i]) },
                    })
                    .collect(),
                electricity_kwh: record.measures.energy_kwh(),
            })
            .collect()
    }

    pub fn records(&self) -> &[StepRecord] {
        &self.records
    }

    pub fn setup(&self) -> &BuildingSetup {
        &self.setup
    }

    /// The policy back, for the next run (an agent carries on learning).
    pub fn into_policy(self) -> P {
        self.policy
    }
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> &str {
    panic
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| panic.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("no message")
}

/// One zone's comfort statistics, where it reads each measure.
struct ZoneComfort {
    pmv: Option<ComfortStats>,
    illuminance: Option<ComfortStats>,
    co2: Option<ComfortStats>,
}

/// What the step that ended in `observation` measured, with the inputs that
/// were in effect during it (`applied`, in wire order).
pub fn measure(setup: &BuildingSetup, applied: &[f64], observation: &Observation<'_>) -> StepMeasures {
    let get = |sensor| observation.get(sensor);
    let joules = |sensor| get(sensor).unwrap_or(0.0);
    let dimming = setup
        .roles
        .actuator_index(Actuator::Dimming)
        .map(|i| applied[i])
        .or_else(|| get(Sensor::Dimming))
        .unwrap_or(0.0);
    StepMeasures {
        occupied: get(Sensor::Occupants).is_some_and(|n| n > 0.0),
        pmv: get(Sensor::Pmv),
        illuminance: get(Sensor::DaylightIlluminance).map(|daylight| daylight + dimming * setup.design_illuminance_lux),
        co2: get(Sensor::Co2),
        hvac_kwh: kwh(joules(Sensor::HeatingCoilEnergy)
            + joules(Sensor::CoolingCoilEnergy)
            + joules(Sensor::FanEnergy)),
        lights_kwh: kwh(joules(Sensor::LightsEnergy)),
        heating_kwh: kwh(joules(Sensor::HeatingCoilEnergy)),
        cooling_kwh: kwh(joules(Sensor::CoolingCoilEnergy)),
        fans_kwh: kwh(joules(Sensor::FanEnergy)),
    }
}

impl<P: Policy> Controller for BuildingController<P> {
    fn start(&mut self, layout: &Layout) -> Result<(), ControlError> {
        let roles = &self.setup.roles;
        if layout.inputs.len() != roles.actuators.len() || layout.outputs.len() != roles.sensors.len() {
            return Err(ControlError::new(format!(
                "the building maps {} actuators and {} sensors, the session exchanges {} inputs and {} outputs",
                roles.actuators.len(),
                roles.sensors.len(),
                layout.inputs.len(),
                layout.outputs.len()
            )));
        }
        self.applied = roles.actuators.iter().map(|a| a.initial).collect();
        self.metrics = Metrics::new(self.setup.reward.ranges);
        self.records.clear();
        self.choosing_s = 0.0;
        Ok(())
    }

    fn decide(&mut self, step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError> {
        let observation = Observation::new(&self.setup.roles, step.outputs);
        let seconds = Duration::try_milliseconds((step.time * 1000.0).round() as i64)
            .ok_or_else(|| ControlError::new(format!("time stamp {} s is out of range", step.time)))?;
        let clock = self.setup.start + seconds;
        // The exchange at t = 0 carries the last warm-up step: not scored.
        let (reward, measures) = if step.time > 0.0 {
            let measures = measure(&self.setup, &self.applied, &observation);
            let terms = self.setup.reward.terms(&measures);
            self.metrics.add(&measures, &terms);
            self.records.push(StepRecord {
                time: step.time,
                clock,
                outputs: step.outputs.to_vec(),
                applied: self.applied.clone(),
                measures,
                terms,
            });
            (Some(terms), Some(measures))
        } else {
            (None, None)
        };
        let context = Context { time: step.time, clock, observation, reward, measures };
        let choosing = Instant::now();
        let actuation = match catch_unwind(AssertUnwindSafe(|| self.policy.act(&context))) {
            Ok(Ok(actuation)) if actuation.is_finite() => actuation,
            failed => {
                let cause = match failed {
                    Ok(Ok(actuation)) => format!("it returned a non-finite action ({actuation:?})"),
                    Ok(Err(error)) => format!("{error}"),
                    Err(panic) => format!("it panicked: {}", panic_message(&*panic)),
                };
                let Some(fallback) = &mut self.fallback else {
                    return Err(ControlError::new(format!("the policy failed at t = {} s: {cause}", step.time)));
                };
                if self.fallback_steps == 0 {
                    tracing::error!(
                        time = step.time,
                        "the policy failed: {cause}; the rule-based policy answers this step and every other it fails"
                    );
                }
                self.fallback_steps += 1;
                fallback.act(&context)?
            }
        };
        self.choosing_s += choosing.elapsed().as_secs_f64();
        for ((input, wire), previous) in inputs.iter_mut().zip(&self.setup.roles.actuators).zip(&self.applied) {
            *input = actuation.get(wire.role).unwrap_or(*previous).clamp(wire.min, wire.max);
        }
        self.applied.copy_from_slice(inputs);
        Ok(())
    }

    fn finish(&mut self, end: SessionEnd) {
        if end == SessionEnd::Finished {
            self.policy.end_of_episode();
        }
    }

    fn cancelled(&self) -> bool {
        self.policy.cancelled()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actions::Actuation;
    use crate::policy::FixedPolicy;
    use crate::roles::{ActuatorWire, Input, SensorWire};
    use chrono::NaiveDate;

    fn setup() -> BuildingSetup {
        let sensor = |role| SensorWire { role, key: "K".into(), variable: "V".into() };
        BuildingSetup {
            roles: RoleMap {
                actuators: vec![
                    ActuatorWire {
                        role: Actuator::Dimming,
                        input: Input::Schedule("Dimming".into()),
                        min: 0.0,
                        max: 1.0,
                        initial: 1.0,
                    },
                    ActuatorWire {
                        role: Actuator::HeatingSetpoint,
                        input: Input::Schedule("HtgSP".into()),
                        min: 10.0,
                        max: 30.0,
                        initial: 20.0,
                    },
                ],
                sensors: vec![
                    sensor(Sensor::Occupants),
                    sensor(Sensor::DaylightIlluminance),
                    sensor(Sensor::Pmv),
                    sensor(Sensor::Co2),
                    sensor(Sensor::HeatingCoilEnergy),
                    sensor(Sensor::LightsEnergy),
                ],
            },
            reward: RewardConfig::default(),
            design_illuminance_lux: 500.0,
            start: NaiveDate::from_ymd_opt(2017, 1, 2).unwrap().and_hms_opt(0, 0, 0).unwrap(),
            kpi_site: crate::kpi::KpiSite {
                comfort: Default::default(),
                tariff: Default::default(),
                floor_area_m2: 100.0,
                zone_areas_m2: None,
            },
        }
    }

    fn layout(setup: &BuildingSetup) -> Layout {
        Layout {
            inputs: setup.roles.actuators.iter().map(|a| a.input.name().to_owned()).collect(),
            outputs: setup.roles.sensors.iter().map(|s| s.role.name().into()).collect(),
        }
    }

    #[test]
    fn scores_each_step_with_the_inputs_that_were_in_effect() {
        let setup = setup();
        let half_dim = Actuation { dimming: Some(0.5), ..Actuation::default() };
        let mut controller = BuildingController::new(setup.clone(), FixedPolicy(half_dim));
        controller.start(&layout(&setup)).unwrap();
        let mut inputs = [0.0; 2];
        // t = 0: the warm-up step, not scored; the first decision dims to 0.5
        // and keeps the heating setpoint at its initial value.
        let outputs = [5.0, 200.0, 0.1, 600.0, 3.6e6, 1.8e6];
        controller.decide(&Step { time: 0.0, index: 0, outputs: &outputs }, &mut inputs).unwrap();
        assert_eq!(inputs, [0.5, 20.0]);
        assert!(controller.records().is_empty());
        controller.decide(&Step { time: 900.0, index: 1, outputs: &outputs }, &mut inputs).unwrap();
        let record = &controller.records()[0];
        assert_eq!(record.applied, [0.5, 20.0]);
        assert_eq!(record.measures.illuminance, Some(200.0 + 0.5 * 500.0));
        assert_eq!((record.measures.hvac_kwh, record.measures.lights_kwh), (1.0, 0.5));
        assert_eq!(record.clock.to_string(), "2017-01-02 00:15:00");
        let summary = controller.summary();
        assert_eq!(summary.steps, 1);
        assert_eq!(summary.illuminance.violation_rate, 1.0, "450 lux is below 500");
    }

    #[test]
    fn each_energy_meter_is_kept_apart_and_the_parts_add_up_to_the_total() {
        let mut setup = setup();
        let sensor = |role| SensorWire { role, key: "K".into(), variable: "V".into() };
        setup.roles.sensors.extend([sensor(Sensor::CoolingCoilEnergy), sensor(Sensor::FanEnergy)]);
        let index = |role| setup.roles.sensors.iter().position(|s| s.role == role).unwrap();
        // (heating, cooling, fan, lights) in joules: each alone, and all at once.
        for joules in
            [[3.6e6, 0.0, 0.0, 0.0], [0.0, 7.2e6, 0.0, 0.0], [0.0, 0.0, 1.8e6, 0.0], [1.0e6, 2.0e6, 3.0e5, 9.0e5]]
        {
            let mut outputs = vec![0.0; setup.roles.sensors.len()];
            outputs[index(Sensor::HeatingCoilEnergy)] = joules[0];
            outputs[index(Sensor::CoolingCoilEnergy)] = joules[1];
            outputs[index(Sensor::FanEnergy)] = joules[2];
            outputs[index(Sensor::LightsEnergy)] = joules[3];
            let observation = Observation::new(&setup.roles, &outputs);
            let m = measure(&setup, &[1.0, 20.0], &observation);
            let expected = joules.map(|j| j / 3.6e6);
            assert_eq!([m.heating_kwh, m.cooling_kwh, m.fans_kwh, m.lights_kwh], expected, "{joules:?}");
            assert!((m.heating_kwh + m.cooling_kwh + m.fans_kwh - m.hvac_kwh).abs() < 1e-12, "{joules:?}: {m:?}");
        }
    }

    /// A policy that fails in the way it is told to, from its second step on.
    struct Failing(&'static str, u32);

    impl Policy for Failing {
        fn act(&mut self, _context: &Context<'_>) -> Result<Actuation, ControlError> {
            self.1 += 1;
            if self.1 == 1 {
                return Ok(Actuation { dimming: Some(0.25), ..Actuation::default() });
            }
            match self.0 {
                "error" => Err(ControlError::new("libtorch: out of memory")),
                "nan" => Ok(Actuation { dimming: Some(f64::NAN), ..Actuation::default() }),
                _ => panic!("a bug in the policy"),
            }
        }
    }

    #[test]
    fn a_failing_policy_is_answered_by_the_rule_based_one_and_counted() {
        let setup = setup();
        // 10:00 on a Monday: the rule-based lights are on, at full output.
        let outputs = [5.0, 200.0, 0.1, 600.0, 0.0, 0.0];
        let at = |hours: f64| 36000.0 + hours * 900.0;
        for failure in ["error", "nan", "panic"] {
            let mut controller = BuildingController::new(setup.clone(), Failing(failure, 0));
            controller.start(&layout(&setup)).unwrap();
            let mut inputs = [0.0; 2];
            controller.decide(&Step { time: at(0.0), index: 0, outputs: &outputs }, &mut inputs).unwrap();
            assert_eq!(inputs[0], 0.25, "{failure}: the policy's own answer");
            for step in 1..4 {
                controller
                    .decide(&Step { time: at(step as f64), index: step, outputs: &outputs }, &mut inputs)
                    .unwrap();
                assert_eq!(inputs[0], 1.0, "{failure}: the rule-based lights at step {step}");
                assert!(inputs.iter().all(|v| v.is_finite()));
            }
            assert_eq!(controller.summary().fallback_steps, 3, "{failure}");
            assert_eq!(controller.summary().steps, 4, "the run went on");

            let mut fatal = BuildingController::new(setup.clone(), Failing(failure, 0)).without_fallback();
            fatal.start(&layout(&setup)).unwrap();
            fatal.decide(&Step { time: at(0.0), index: 0, outputs: &outputs }, &mut inputs).unwrap();
            let error = fatal.decide(&Step { time: at(1.0), index: 1, outputs: &outputs }, &mut inputs).unwrap_err();
            assert!(error.to_string().starts_with("the policy failed at t = 36900 s"), "{failure}: {error}");
        }
    }

    #[test]
    fn a_layout_of_another_building_is_refused() {
        let setup = setup();
        let mut controller = BuildingController::new(setup, FixedPolicy(Actuation::default()));
        let error = controller.start(&Layout { inputs: vec!["x".into()], outputs: vec![] }).unwrap_err();
        assert!(error.to_string().contains("maps 2 actuators and 6 sensors"), "{error}");
    }
}
