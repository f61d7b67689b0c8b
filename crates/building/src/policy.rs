//! Policies: what decides the actuation each step, given the building's
//! view of the exchange. The agent crates implement [`Policy`] too.

use std::collections::VecDeque;

use chrono::{Datelike, NaiveDateTime, Timelike, Weekday};

use octopus_control::{ControlError, Controller, Layout, Step};

use crate::actions::Actuation;
use crate::observation::Observation;
use crate::reward::{RewardTerms, StepMeasures};
use crate::roles::{Actuator, RoleMap, Sensor};

/// What a policy sees at one decision.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// Seconds since the start of the run period; the decision applies to
    /// `[time, time + Δt]`.
    pub time: f64,
    /// The wall-clock date and time at `time`, in the run period's calendar.
    pub clock: NaiveDateTime,
    pub observation: Observation<'a>,
    /// The reward of the step that just ended; None at the warm-up exchange.
    pub reward: Option<RewardTerms>,
    /// What the step that just ended measured (energy, comfort), the
    /// reward's inputs; None at the warm-up exchange.
    pub measures: Option<StepMeasures>,
}

/// A policy for the building's actuators.
pub trait Policy: Send {
    /// The actuation to apply from `context.time` on; an error ends the session.
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError>;

    /// The run period ended (a truncation: the building goes on).
    fn end_of_episode(&mut self) {}

    /// The run is to end now ([`octopus_control::Controller::cancelled`]).
    fn cancelled(&self) -> bool {
        false
    }
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        (**self).act(context)
    }
    fn end_of_episode(&mut self) {
        (**self).end_of_episode()
    }
    fn cancelled(&self) -> bool {
        (**self).cancelled()
    }
}

/// A wire-level [`Controller`] (one value per input, in wire order) used as
/// a building policy, so that its runs are measured like any other.
pub struct InWireOrder<C> {
    pub inner: C,
    actuators: Vec<Actuator>,
    index: u64,
    values: Vec<f64>,
}

impl<C: Controller> InWireOrder<C> {
    /// `layout` is what the session will exchange; `start` is called now.
    pub fn new(mut inner: C, roles: &RoleMap, layout: &Layout) -> Result<InWireOrder<C>, ControlError> {
        inner.start(layout)?;
        let actuators: Vec<Actuator> = roles.actuators.iter().map(|a| a.role).collect();
        let values = vec![0.0; actuators.len()];
        Ok(InWireOrder { inner, actuators, index: 0, values })
    }
}

impl<C: Controller> Policy for InWireOrder<C> {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let step = Step { time: context.time, index: self.index, outputs: context.observation.outputs() };
        self.index += 1;
        self.inner.decide(&step, &mut self.values)?;
        let mut actuation = Actuation::default();
        for (&role, &value) in self.actuators.iter().zip(&self.values) {
            actuation.set(role, value);
        }
        Ok(actuation)
    }
}

/// Office hours: weekdays, `[start, end)` hours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfficeHours {
    pub start_hour: f64,
    pub end_hour: f64,
}

impl Default for OfficeHours {
    /// 8:00 to 18:00, as the bundled office's occupancy schedule.
    fn default() -> OfficeHours {
        OfficeHours { start_hour: 8.0, end_hour: 18.0 }
    }
}

impl OfficeHours {
    pub fn contains(&self, clock: NaiveDateTime) -> bool {
        let weekday = !matches!(clock.weekday(), Weekday::Sat | Weekday::Sun);
        let hour = f64::from(clock.hour()) + f64::from(clock.minute()) / 60.0;
        weekday && hour >= self.start_hour && hour < self.end_hour
    }
}

/// Degrees Fahrenheit to Celsius.
pub fn celsius(fahrenheit: f64) -> f64 {
    (fahrenheit - 32.0) * 5.0 / 9.0
}

/// The paper's rule-based baseline (§V-B, the LEED Gold campus policy):
/// heating 70 °F and cooling 74 °F, kept within the policy's bounds
/// (cooling 72–80 °F, heating 65–72 °F, heating ≤ cooling − 1 °F); lights at
/// full output during office hours and off outside them; blind and window
/// closed.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleBased {
    pub heating_f: f64,
    pub cooling_f: f64,
    pub lighting: OfficeHours,
}

impl Default for RuleBased {
    fn default() -> RuleBased {
        RuleBased { heating_f: 70.0, cooling_f: 74.0, lighting: OfficeHours::default() }
    }
}

impl RuleBased {
    /// The setpoints after the policy's limits: an adjustment that would
    /// break them moves both setpoints together.
    pub fn setpoints_f(&self) -> (f64, f64) {
        let mut cooling = self.cooling_f.clamp(72.0, 80.0);
        let mut heating = self.heating_f.clamp(65.0, 72.0);
        if heating > cooling - 1.0 {
            let shift = heating - (cooling - 1.0);
            heating -= shift / 2.0;
            cooling += shift / 2.0;
        }
        (heating, cooling)
    }
}

impl Policy for RuleBased {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let (heating, cooling) = self.setpoints_f();
        Ok(Actuation {
            heating_setpoint: Some(celsius(heating)),
            cooling_setpoint: Some(celsius(cooling)),
            dimming: Some(if self.lighting.contains(context.clock) { 1.0 } else { 0.0 }),
            slat_angle: Some(180.0),
            window_opening: Some(0.0),
        })
    }
}

/// The rule-based baseline with the night and weekend setback practitioners
/// run: the same setpoints while the HVAC schedule is on (weekdays from a
/// pre-start hour to the end of office hours), wide ones otherwise; lights,
/// blind and window as [`RuleBased`]. Comfort counts occupied steps only,
/// so this is the honest baseline for how much an agent's saving a
/// schedule alone already gets.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleBasedSetback {
    pub occupied: RuleBased,
    /// Heating and cooling setpoints outside the HVAC schedule, °F.
    pub unoccupied_f: (f64, f64),
    /// When the HVAC runs at the occupied setpoints.
    pub hvac_hours: OfficeHours,
}

impl Default for RuleBasedSetback {
    /// 72/74 °F while on, 62/85 °F while off, on from 5:00 on weekdays.
    ///
    /// Why not the rule-based 70/74 °F with ASHRAE's 60/85 °F off and a
    /// 6:00 start: measured on the office in Chicago's January, the room's
    /// mass cools overnight and at weekends and the occupied PMV falls to a
    /// mean of −0.56 with 73 % of occupied steps outside ±0.5 (rule-based:
    /// −0.37, 3.9 %); a 4:00 start still gives 59 %. A practitioner then
    /// raises the occupied heating setpoint and the setback floor: these
    /// values give −0.33 and 6.1 % at 1870 kWh against 2064 kWh (−9 %),
    /// and in July 720 kWh against 1125 (−36 %) at 0 % violation.
    fn default() -> RuleBasedSetback {
        RuleBasedSetback {
            occupied: RuleBased { heating_f: 72.0, ..RuleBased::default() },
            unoccupied_f: (62.0, 85.0),
            hvac_hours: OfficeHours { start_hour: 5.0, end_hour: 18.0 },
        }
    }
}

impl RuleBasedSetback {
    /// Whether a building has both setpoints for it to set back.
    pub fn fits(roles: &RoleMap) -> bool {
        roles.has(Actuator::HeatingSetpoint) && roles.has(Actuator::CoolingSetpoint)
    }
}

impl Policy for RuleBasedSetback {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let mut actuation = self.occupied.act(context)?;
        if !self.hvac_hours.contains(context.clock) {
            let (heating, cooling) = self.unoccupied_f;
            actuation.heating_setpoint = Some(celsius(heating));
            actuation.cooling_setpoint = Some(celsius(cooling));
        }
        Ok(actuation)
    }
}

/// The same actuation every step (what-if runs, physics tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedPolicy(pub Actuation);

impl Policy for FixedPolicy {
    fn act(&mut self, _: &Context<'_>) -> Result<Actuation, ControlError> {
        Ok(self.0)
    }
}

/// The lockout of a mixed-mode building's natural ventilation: the window
/// may open only while the outdoor air is at least `min_outdoor_c` and
/// cooler than the room, when opening it can only cool what would otherwise
/// be cooled mechanically. Below that limit an opening adds heating load
/// (and draughts); above the room's temperature it adds cooling load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowLockout {
    pub min_outdoor_c: f64,
    /// With it, the room must also be at least this much above the heating
    /// setpoint in effect: the window/HVAC interlock that keeps cool night
    /// air from switching the reheat on. Measured under DDQN-HVAC's
    /// setpoints in July, which keep the heating setpoint near the room's
    /// temperature at night, a window an eighth open on the lockout alone
    /// cost 12 % more energy in Chicago and saved 2.5 % in Merced; with a
    /// 1 K margin it saved 0.5 % and 6 %.
    pub heating_margin_k: Option<f64>,
    /// With it, the window contact: while the window is open the heating
    /// setpoint drops to this (°C), as a room's HVAC goes to its protection
    /// setpoint when a window contact opens, so that the air let in to cool
    /// the room is not heated again.
    pub contact_heating_c: Option<f64>,
    /// With it, the heating season's lockout: the window stays closed while
    /// the prevailing outdoor temperature (the mean of the last 24 hours'
    /// readings, [`PrevailingOutdoor`]) is under this (°C). A mild winter
    /// afternoon passes the one-step conditions, but under the contact the
    /// opening then lets the room cool past comfort: under DDQN-HVAC's
    /// setpoints in Merced's January a window an eighth open on the lockout
    /// and contact took the PMV violation from 0.5 % to 6.7 %.
    pub prevailing_min_c: Option<f64>,
}

impl WindowLockout {
    /// Whether the window may open; a missing reading keeps it closed.
    pub fn allows(&self, outdoor_c: Option<f64>, indoor_c: Option<f64>, heating_setpoint_c: Option<f64>) -> bool {
        let (Some(outdoor), Some(indoor)) = (outdoor_c, indoor_c) else { return false };
        let warm_enough = match (self.heating_margin_k, heating_setpoint_c) {
            (None, _) => true,
            (Some(margin), Some(heating)) => indoor >= heating + margin,
            (Some(_), None) => false,
        };
        outdoor >= self.min_outdoor_c && outdoor < indoor && warm_enough
    }

    /// Whether the heating season's lockout keeps the window closed at the
    /// prevailing outdoor temperature `prevailing_c`; none without history.
    pub fn in_heating_season(&self, prevailing_c: Option<f64>) -> bool {
        match (self.prevailing_min_c, prevailing_c) {
            (None, _) => false,
            (Some(limit), Some(prevailing)) => prevailing < limit,
            (Some(_), None) => true,
        }
    }

    /// Closes `actuation`'s window unless the lockout allows opening it,
    /// read from `observation`, the prevailing outdoor temperature and the
    /// heating setpoint `actuation` asks for; with the contact, turns the
    /// heating down while the window stays open.
    pub fn apply(&self, observation: &Observation<'_>, prevailing_c: Option<f64>, actuation: &mut Actuation) {
        let (outdoor, indoor) =
            (observation.get(Sensor::OutdoorTemperature), observation.get(Sensor::IndoorTemperature));
        if !self.allows(outdoor, indoor, actuation.heating_setpoint) || self.in_heating_season(prevailing_c) {
            actuation.window_opening = Some(0.0);
        }
        let open = actuation.window_opening.is_some_and(|opening| opening > 0.0);
        if let (true, Some(contact)) = (open, self.contact_heating_c) {
            actuation.heating_setpoint =
                Some(actuation.heating_setpoint.map_or(contact, |heating| heating.min(contact)));
        }
    }
}

/// The prevailing outdoor temperature: the mean of the outdoor readings of
/// the last 24 hours of the run period (fewer at its start), the running
/// mean by which adaptive-comfort practice tells the seasons apart.
#[derive(Debug, Clone, Default)]
pub struct PrevailingOutdoor {
    /// (seconds since the run period's start, °C), oldest first.
    readings: VecDeque<(f64, f64)>,
    sum: f64,
}

impl PrevailingOutdoor {
    const SPAN_S: f64 = 24.0 * 3600.0;

    /// Takes the reading at `time` (none is skipped) and returns the mean
    /// over the 24 hours up to it; None before the first reading.
    pub fn update(&mut self, time: f64, outdoor_c: Option<f64>) -> Option<f64> {
        if let Some(outdoor) = outdoor_c {
            self.readings.push_back((time, outdoor));
            self.sum += outdoor;
        }
        while let Some(&(at, oldest)) = self.readings.front() {
            if time - at < Self::SPAN_S {
                break;
            }
            self.readings.pop_front();
            self.sum -= oldest;
        }
        (!self.readings.is_empty()).then(|| self.sum / self.readings.len() as f64)
    }

    /// A new run period: no history.
    pub fn reset(&mut self) {
        self.readings.clear();
        self.sum = 0.0;
    }
}

/// A [`WindowLockout`] with the outdoor history its heating-season
/// condition reads: what a policy holds to apply the lockout each step.
#[derive(Debug, Clone)]
pub struct WindowGuard {
    pub lockout: WindowLockout,
    prevailing: PrevailingOutdoor,
}

impl WindowGuard {
    pub fn new(lockout: WindowLockout) -> WindowGuard {
        WindowGuard { lockout, prevailing: PrevailingOutdoor::default() }
    }

    /// [`WindowLockout::apply`] at `context`'s step; call once per decision.
    pub fn apply(&mut self, context: &Context<'_>, actuation: &mut Actuation) {
        let prevailing = self.prevailing.update(context.time, context.observation.get(Sensor::OutdoorTemperature));
        self.lockout.apply(&context.observation, prevailing, actuation);
    }

    /// A new run period: no outdoor history.
    pub fn reset(&mut self) {
        self.prevailing.reset();
    }
}

/// Daylight-responsive dimming, as energy codes require of daylit offices
/// (ASHRAE 90.1 §9.4.1.1): the lights at the level that keeps `target_lux`
/// at the desk with the daylight last measured there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaylightDimming {
    pub target_lux: f64,
    /// What the lights add at the desk at full output.
    pub design_lux: f64,
}

impl DaylightDimming {
    /// The dimming level for `daylight_lux`; full output without a reading.
    pub fn level(&self, daylight_lux: Option<f64>) -> f64 {
        daylight_lux.map_or(1.0, |daylight| ((self.target_lux - daylight) / self.design_lux).clamp(0.0, 1.0))
    }
}

/// The daylight a dimming decision can count on. The desk's daylight comes
/// one 15-minute step late, and a blind that moves makes the last reading
/// stale: in the office the reading after a move still showed the angle
/// before it (149 lux with the blind just closed). So while the blind moves,
/// in the step just measured or in the one decided now, no daylight counts.
/// Replayed on the July runs of agents trained with a 520-lux floor, this
/// took the illuminance violation from 5.0–8.5 % to 0.7–1.5 % for 10–17 kWh
/// more light a month.
#[derive(Debug, Clone, Default)]
pub struct DaylightReading {
    blind_before: Option<f64>,
}

impl DaylightReading {
    /// The usable daylight at the desk, lux, for a step whose blind will be
    /// at `next_slat_angle`; call once per decision.
    pub fn usable(&mut self, observation: &Observation<'_>, next_slat_angle: Option<f64>) -> Option<f64> {
        let blind = observation.get(Sensor::BlindAngle);
        let moved = |a: Option<f64>, b: Option<f64>| matches!((a, b), (Some(a), Some(b)) if (a - b).abs() > 0.5);
        let stale = moved(self.blind_before, blind) || moved(blind, next_slat_angle);
        self.blind_before = blind;
        if stale {
            Some(0.0)
        } else {
            observation.get(Sensor::DaylightIlluminance)
        }
    }

    /// A new run period: nothing measured yet.
    pub fn reset(&mut self) {
        self.blind_before = None;
    }
}

/// Another policy whose lights, within office hours, follow the daylight
/// (`--daylight-dimming`): what daylight harvesting saves under it.
pub struct DaylightDimmed<P> {
    pub inner: P,
    pub dimming: DaylightDimming,
    pub hours: OfficeHours,
    pub reading: DaylightReading,
}

impl<P: Policy> Policy for DaylightDimmed<P> {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let mut actuation = self.inner.act(context)?;
        let daylight = self.reading.usable(&context.observation, actuation.slat_angle);
        if self.hours.contains(context.clock) {
            actuation.dimming = Some(self.dimming.level(daylight));
        }
        Ok(actuation)
    }

    fn end_of_episode(&mut self) {
        self.reading.reset();
        self.inner.end_of_episode()
    }
}

/// Another policy whose window the lockout closes whenever it does not
/// allow an opening: natural ventilation on a rule (`--set window_opening=…`
/// with `--window-lockout`), or any controller's window made safe.
pub struct LockedWindow<P> {
    pub inner: P,
    pub guard: WindowGuard,
}

impl<P: Policy> Policy for LockedWindow<P> {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let mut actuation = self.inner.act(context)?;
        self.guard.apply(context, &mut actuation);
        Ok(actuation)
    }

    fn end_of_episode(&mut self) {
        self.guard.reset();
        self.inner.end_of_episode()
    }
}

/// The heating setback that energy codes require of an office's HVAC
/// (ASHRAE 90.1 §6.4.3.3.2: setback controls with an optimum start): outside
/// the HVAC schedule the heating setpoint is at most `cap_c`, whatever a
/// controller asks; within it, from a pre-start hour to the end of office
/// hours on weekdays, every setpoint stands. A controller chooses below the
/// cap freely, and the fixed pre-start leaves it the hours to warm the
/// room's mass before the occupants come: within them an agent decides when
/// and how hard to warm up, the work an optimum-start controller does.
///
/// Why: the trained agents' January heating outside those hours scatters
/// upwards where the energy is the only reward term that tells their
/// choices apart (Merced: BDQ asked for 18 °C or more in 398 of 2096
/// unoccupied steps, DDQN-HVAC in 112, for 81 kWh more heating). The
/// setback baseline's own floor and hours ([`RuleBasedSetback`]) are what
/// this office was measured to keep its occupied comfort with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatingSetback {
    pub cap_c: f64,
    pub hvac_hours: OfficeHours,
}

impl HeatingSetback {
    /// The cap at `cap_c` outside the setback baseline's HVAC hours.
    pub fn with_cap(cap_c: f64) -> HeatingSetback {
        HeatingSetback { cap_c, hvac_hours: RuleBasedSetback::default().hvac_hours }
    }

    /// Caps `actuation`'s heating setpoint outside the HVAC hours; one left
    /// to the building's own schedule is set to the cap there.
    pub fn apply(&self, clock: NaiveDateTime, actuation: &mut Actuation) {
        if !self.hvac_hours.contains(clock) {
            actuation.heating_setpoint =
                Some(actuation.heating_setpoint.map_or(self.cap_c, |heating| heating.min(self.cap_c)));
        }
    }
}

/// "heating at most 16.67 °C outside weekdays 5:00–18:00": what runs and
/// training say of the rule.
impl std::fmt::Display for HeatingSetback {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let OfficeHours { start_hour, end_hour } = self.hvac_hours;
        write!(f, "heating at most {} °C outside weekdays {start_hour}:00–{end_hour}:00", self.cap_c)
    }
}

/// Another policy under the [`HeatingSetback`] (`--heating-setback`).
pub struct CappedHeating<P> {
    pub inner: P,
    pub setback: HeatingSetback,
}

impl<P: Policy> Policy for CappedHeating<P> {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let mut actuation = self.inner.act(context)?;
        self.setback.apply(context.clock, &mut actuation);
        Ok(actuation)
    }

    fn end_of_episode(&mut self) {
        self.inner.end_of_episode()
    }
}

/// The rules a learning agent acts under, whatever its branches choose, in
/// the order they apply: actuators outside the branches follow the
/// rule-based baseline, the lights' scheduled shutoff, the heating setback,
/// the window lockout (whose interlock reads the setpoint in effect), and
/// the daylight floor. The Octopus agents and the Python environment's
/// actions go through the same rules, so an agent acted from Python runs as
/// it does here.
#[derive(Debug, Clone, Default)]
pub struct AgentRules {
    /// Actuators the action leaves alone follow it (lights on the office
    /// schedule, blind and window closed), as the paper sets its baselines.
    pub baseline: RuleBased,
    /// Lights off outside the baseline's office hours (an energy code's
    /// automatic shutoff).
    pub lights_scheduled_shutoff: bool,
    /// The heating setpoint capped outside the HVAC hours.
    pub heating_setback: Option<HeatingSetback>,
    /// The window closed while the lockout forbids opening it.
    pub window_lockout: Option<WindowGuard>,
    /// Within office hours, the lights never below the daylight-responsive level.
    pub daylight_floor: Option<DaylightDimming>,
    pub daylight: DaylightReading,
}

impl AgentRules {
    /// The actuation for `chosen` (what the branches chose) under the rules.
    pub fn apply(&mut self, context: &Context<'_>, chosen: &Actuation) -> Result<Actuation, ControlError> {
        let mut actuation = self.baseline.act(context)?;
        actuation.overlay(chosen);
        if self.lights_scheduled_shutoff && !self.baseline.lighting.contains(context.clock) {
            actuation.dimming = Some(0.0);
        }
        if let Some(setback) = self.heating_setback {
            setback.apply(context.clock, &mut actuation);
        }
        if let Some(guard) = self.window_lockout.as_mut() {
            guard.apply(context, &mut actuation);
        }
        if let Some(floor) = self.daylight_floor {
            let daylight = self.daylight.usable(&context.observation, actuation.slat_angle);
            if self.baseline.lighting.contains(context.clock) {
                let level = floor.level(daylight);
                actuation.dimming = Some(actuation.dimming.map_or(level, |dimming| dimming.max(level)));
            }
        }
        Ok(actuation)
    }

    /// Forgets what the rules remember of the run (a new episode).
    pub fn reset(&mut self) {
        self.daylight.reset();
        if let Some(guard) = self.window_lockout.as_mut() {
            guard.reset();
        }
    }
}

/// Another policy with some actuators held at fixed values, whatever it
/// chooses: what one subsystem costs or saves under a trained agent, without
/// training it again.
pub struct Holding<P> {
    pub inner: P,
    pub held: Actuation,
}

impl<P: Policy> Policy for Holding<P> {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let mut actuation = self.inner.act(context)?;
        actuation.overlay(&self.held);
        Ok(actuation)
    }

    fn end_of_episode(&mut self) {
        self.inner.end_of_episode()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::NaiveDate;

    /// A building that reports these sensors, in this order, and takes no input.
    fn sensing(sensors: &[Sensor]) -> RoleMap {
        use crate::roles::SensorWire;
        let wire = |&role| SensorWire { role, key: "K".into(), variable: "V".into() };
        RoleMap { actuators: vec![], sensors: sensors.iter().map(wire).collect() }
    }

    #[test]
    fn rule_based_setpoints_are_70_and_74_f() {
        let (heating, cooling) = RuleBased::default().setpoints_f();
        assert_eq!((heating, cooling), (70.0, 74.0));
        assert!((celsius(70.0) - 21.111_111).abs() < 1e-6);
        assert!((celsius(74.0) - 23.333_333).abs() < 1e-6);
    }

    #[test]
    fn rule_based_limits_hold() {
        let cases = [((60.0, 90.0), (65.0, 80.0)), ((72.0, 72.0), (71.5, 72.5)), ((71.0, 73.0), (71.0, 73.0))];
        for ((heating_f, cooling_f), expected) in cases {
            let policy = RuleBased { heating_f, cooling_f, ..RuleBased::default() };
            assert_eq!(policy.setpoints_f(), expected, "{heating_f}/{cooling_f}");
        }
    }

    #[test]
    fn setback_widens_the_setpoints_outside_the_hvac_schedule_only() {
        let roles = RoleMap::default();
        let at = |d, h| NaiveDate::from_ymd_opt(2017, 1, d).unwrap().and_hms_opt(h, 0, 0).unwrap();
        let mut policy = RuleBasedSetback::default();
        // Monday 2 January: off at 4:00, on at 5:00 (pre-start) and at noon,
        // off at 18:00; Sunday 1 January off all day.
        let cases = [(at(2, 4), 62.0), (at(2, 5), 72.0), (at(2, 12), 72.0), (at(2, 18), 62.0), (at(1, 12), 62.0)];
        for (clock, heating_f) in cases {
            let context =
                Context { time: 0.0, clock, observation: Observation::new(&roles, &[]), reward: None, measures: None };
            let actuation = policy.act(&context).unwrap();
            assert!((actuation.heating_setpoint.unwrap() - celsius(heating_f)).abs() < 1e-9, "{clock}");
            let cooling_f = if heating_f == 72.0 { 74.0 } else { 85.0 };
            assert!((actuation.cooling_setpoint.unwrap() - celsius(cooling_f)).abs() < 1e-9, "{clock}");
            let lights = if policy.occupied.lighting.contains(clock) { 1.0 } else { 0.0 };
            assert_eq!(
                (actuation.dimming, actuation.slat_angle, actuation.window_opening),
                (Some(lights), Some(180.0), Some(0.0))
            );
        }
    }

    #[test]
    fn the_heating_setback_caps_heating_outside_the_hvac_hours_only() {
        let roles = RoleMap::default();
        let at = |d, h| NaiveDate::from_ymd_opt(2017, 1, d).unwrap().and_hms_opt(h, 0, 0).unwrap();
        let asks = |heating: Option<f64>| Actuation { heating_setpoint: heating, ..Actuation::default() };
        let mut capped =
            CappedHeating { inner: FixedPolicy(asks(Some(21.0))), setback: HeatingSetback::with_cap(16.0) };
        // Monday 2 January: capped at 4:00 and 18:00, free from the 5:00
        // pre-start to the end of office hours; Sunday capped all day.
        let cases = [(at(2, 4), 16.0), (at(2, 5), 21.0), (at(2, 12), 21.0), (at(2, 18), 16.0), (at(1, 12), 16.0)];
        for (clock, heating) in cases {
            let context =
                Context { time: 0.0, clock, observation: Observation::new(&roles, &[]), reward: None, measures: None };
            assert_eq!(capped.act(&context).unwrap().heating_setpoint, Some(heating), "{clock}");
        }
        assert_eq!(HeatingSetback::with_cap(16.67).to_string(), "heating at most 16.67 °C outside weekdays 5:00–18:00");
        // A choice below the cap stands; none asked gets the cap.
        let setback = HeatingSetback::with_cap(16.0);
        for (asked, applied) in [(Some(12.0), Some(12.0)), (None, Some(16.0))] {
            let mut actuation = asks(asked);
            setback.apply(at(1, 3), &mut actuation);
            assert_eq!(actuation.heating_setpoint, applied, "{asked:?}");
        }
    }

    #[test]
    fn holding_overrides_the_held_actuators_and_passes_the_rest() {
        let roles = RoleMap::default();
        let clock = NaiveDate::from_ymd_opt(2017, 1, 2).unwrap().and_hms_opt(12, 0, 0).unwrap();
        let context =
            Context { time: 0.0, clock, observation: Observation::new(&roles, &[]), reward: None, measures: None };
        let inner = RuleBased::default().act(&context).unwrap();
        let held = Actuation { window_opening: Some(0.25), slat_angle: Some(90.0), ..Actuation::default() };
        let actuation = Holding { inner: RuleBased::default(), held }.act(&context).unwrap();
        assert_eq!(actuation, Actuation { window_opening: Some(0.25), slat_angle: Some(90.0), ..inner });
        assert_ne!(inner.window_opening, Some(0.25));
    }

    #[test]
    fn the_window_lockout_opens_only_to_cooler_outdoor_air_above_its_limit() {
        let lockout = WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: None,
            contact_heating_c: None,
            prevailing_min_c: None,
        };
        let with_margin = WindowLockout { heating_margin_k: Some(1.0), ..lockout };
        // (outdoor, indoor, heating setpoint): allowed without and with a 1 K margin.
        let cases = [
            ((Some(18.0), Some(24.0), Some(21.0)), true, true),
            ((Some(15.0), Some(24.0), Some(21.0)), true, true),
            ((Some(14.9), Some(24.0), Some(21.0)), false, false),
            ((Some(24.0), Some(24.0), Some(21.0)), false, false),
            ((Some(30.0), Some(24.0), Some(21.0)), false, false),
            ((Some(18.0), Some(24.0), Some(23.5)), true, false),
            ((Some(18.0), Some(24.0), Some(23.0)), true, true),
            ((Some(18.0), Some(24.0), None), true, false),
            ((None, Some(24.0), Some(21.0)), false, false),
            ((Some(18.0), None, Some(21.0)), false, false),
        ];
        for ((outdoor, indoor, heating), allowed, allowed_with_margin) in cases {
            let at = format!("{outdoor:?} outside, {indoor:?} inside, heating at {heating:?}");
            assert_eq!(lockout.allows(outdoor, indoor, heating), allowed, "{at}");
            assert_eq!(with_margin.allows(outdoor, indoor, heating), allowed_with_margin, "{at}, 1 K margin");
        }
    }

    #[test]
    fn the_prevailing_outdoor_temperature_is_the_mean_of_the_last_24_hours() {
        let hour = 3600.0;
        let mut prevailing = PrevailingOutdoor::default();
        // (hours since the start, reading °C): the mean of the readings within 24 h.
        let cases = [
            (0.0, Some(0.0), Some(0.0)),
            (12.0, Some(12.0), Some(6.0)),
            (18.0, None, Some(6.0)),
            (23.9, Some(24.0), Some(12.0)),
            (24.0, Some(12.0), Some(16.0)),
            (40.0, Some(30.0), Some(22.0)),
            (70.0, None, None),
        ];
        for (at, reading, mean) in cases {
            let got = prevailing.update(at * hour, reading);
            assert_eq!(got.map(|m| (m * 1e9).round() / 1e9), mean, "at {at} h");
        }
        prevailing.update(80.0 * hour, Some(5.0));
        prevailing.reset();
        assert_eq!(prevailing.update(0.0, Some(20.0)), Some(20.0), "a new run period forgets the last");
    }

    #[test]
    fn the_heating_season_keeps_the_window_closed_until_the_last_day_averages_its_limit() {
        let roles = sensing(&[Sensor::OutdoorTemperature, Sensor::IndoorTemperature]);
        let clock = NaiveDate::from_ymd_opt(2017, 1, 16).unwrap().and_hms_opt(14, 0, 0).unwrap();
        let lockout = WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: None,
            contact_heating_c: None,
            prevailing_min_c: None,
        };
        let held = Actuation { window_opening: Some(0.125), ..Actuation::default() };
        let mut one_step =
            LockedWindow { inner: Holding { inner: RuleBased::default(), held }, guard: WindowGuard::new(lockout) };
        let mut season = LockedWindow {
            inner: Holding { inner: RuleBased::default(), held },
            guard: WindowGuard::new(WindowLockout { prevailing_min_c: Some(15.0), ..lockout }),
        };
        // A cold night then a mild afternoon; later a warm spell: (hours,
        // outdoor °C) and the opening without and with the heating season.
        let cases = [
            (0.0, 5.0, 0.0, 0.0),
            (8.0, 8.0, 0.0, 0.0),
            (14.0, 17.0, 0.125, 0.0),
            (30.0, 16.0, 0.125, 0.0),
            (40.0, 20.0, 0.125, 0.125),
            (41.0, 12.0, 0.0, 0.0),
        ];
        for (hours, outdoor, opening, in_season) in cases {
            let outputs = [outdoor, 22.0];
            let context = Context {
                time: hours * 3600.0,
                clock,
                observation: Observation::new(&roles, &outputs),
                reward: None,
                measures: None,
            };
            assert_eq!(one_step.act(&context).unwrap().window_opening, Some(opening), "{hours} h, {outdoor} °C");
            let got = season.act(&context).unwrap().window_opening;
            assert_eq!(got, Some(in_season), "{hours} h, {outdoor} °C, heating season");
        }
        assert!(!lockout.in_heating_season(None));
        assert!(WindowLockout { prevailing_min_c: Some(15.0), ..lockout }.in_heating_season(None));
    }

    #[test]
    fn daylight_dimming_tops_the_daylight_up_to_its_target() {
        let dimming = DaylightDimming { target_lux: 520.0, design_lux: 500.0 };
        let cases = [
            (Some(0.0), 1.0),
            (Some(20.0), 1.0),
            (Some(120.0), 0.8),
            (Some(520.0), 0.0),
            (Some(900.0), 0.0),
            (None, 1.0),
        ];
        for (daylight, level) in cases {
            assert!((dimming.level(daylight) - level).abs() < 1e-12, "{daylight:?} lux");
        }
    }

    #[test]
    fn a_locked_window_closes_what_the_lockout_forbids_and_passes_the_rest() {
        let roles = sensing(&[Sensor::OutdoorTemperature, Sensor::IndoorTemperature]);
        let clock = NaiveDate::from_ymd_opt(2017, 7, 3).unwrap().and_hms_opt(9, 0, 0).unwrap();
        let held = Actuation { window_opening: Some(0.125), slat_angle: Some(90.0), ..Actuation::default() };
        let mut policy = LockedWindow {
            inner: Holding { inner: RuleBased::default(), held },
            guard: WindowGuard::new(WindowLockout {
                min_outdoor_c: 15.0,
                heating_margin_k: None,
                contact_heating_c: None,
                prevailing_min_c: None,
            }),
        };
        // (outdoor, indoor) °C: open only to cooler air at 15 °C or more.
        let cases = [([18.0, 24.0], 0.125), ([12.0, 24.0], 0.0), ([26.0, 24.0], 0.0)];
        for (outputs, opening) in cases {
            let context = Context {
                time: 0.0,
                clock,
                observation: Observation::new(&roles, &outputs),
                reward: None,
                measures: None,
            };
            let actuation = policy.act(&context).unwrap();
            assert_eq!(actuation.window_opening, Some(opening), "{outputs:?}");
            assert_eq!(actuation.slat_angle, Some(90.0), "{outputs:?}");
        }
    }

    #[test]
    fn the_window_contact_lowers_the_heating_setpoint_only_while_the_window_is_open() {
        let roles = sensing(&[Sensor::OutdoorTemperature, Sensor::IndoorTemperature]);
        let contact = WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: None,
            contact_heating_c: Some(15.0),
            prevailing_min_c: None,
        };
        // (outdoor, indoor) °C, (heating, cooling, window) asked:
        // (heating, cooling, window) sent.
        let cases = [
            ([18.0, 24.0], (24.0, 26.0, 0.125), (15.0, 26.0, 0.125)),
            ([18.0, 24.0], (14.0, 16.0, 0.125), (14.0, 16.0, 0.125)),
            ([18.0, 24.0], (24.0, 26.0, 0.0), (24.0, 26.0, 0.0)),
            ([12.0, 24.0], (24.0, 26.0, 0.125), (24.0, 26.0, 0.0)),
            ([26.0, 24.0], (24.0, 26.0, 0.5), (24.0, 26.0, 0.0)),
        ];
        for (outputs, (heating, cooling, window), sent) in cases {
            let observation = Observation::new(&roles, &outputs);
            let mut actuation = Actuation {
                heating_setpoint: Some(heating),
                cooling_setpoint: Some(cooling),
                window_opening: Some(window),
                ..Actuation::default()
            };
            contact.apply(&observation, None, &mut actuation);
            let (heating, cooling, window) = sent;
            let expected = Actuation {
                heating_setpoint: Some(heating),
                cooling_setpoint: Some(cooling),
                window_opening: Some(window),
                ..Actuation::default()
            };
            assert_eq!(actuation, expected, "{outputs:?}");
        }
    }

    #[test]
    fn daylight_counts_only_while_the_blind_stays_put() {
        let roles = sensing(&[Sensor::DaylightIlluminance, Sensor::BlindAngle]);
        let mut reading = DaylightReading::default();
        // (daylight lux, blind angle measured, blind angle next): usable lux.
        let steps = [
            ((150.0, 90.0, 90.0), 150.0),
            ((152.0, 90.0, 90.0), 152.0),
            ((149.0, 90.0, 180.0), 0.0),
            ((149.0, 180.0, 180.0), 0.0),
            ((1.0, 180.0, 180.0), 1.0),
        ];
        for ((daylight, blind, next), usable) in steps {
            let outputs = [daylight, blind];
            let observation = Observation::new(&roles, &outputs);
            assert_eq!(reading.usable(&observation, Some(next)), Some(usable), "{daylight} lux, {blind}° → {next}°");
        }
    }

    #[test]
    fn daylight_dimming_sets_the_lights_within_office_hours_only() {
        let roles = sensing(&[Sensor::DaylightIlluminance]);
        let dimming = DaylightDimming { target_lux: 520.0, design_lux: 500.0 };
        let mut policy = DaylightDimmed {
            inner: RuleBased::default(),
            dimming,
            hours: OfficeHours::default(),
            reading: DaylightReading::default(),
        };
        let at = |h| NaiveDate::from_ymd_opt(2017, 7, 3).unwrap().and_hms_opt(h, 0, 0).unwrap();
        // (hour, daylight lux): the rule-based lights are full in office hours, off outside.
        let cases = [((12, 120.0), 0.8), ((9, 600.0), 0.0), ((20, 120.0), 0.0), ((7, 0.0), 0.0)];
        for ((hour, daylight), level) in cases {
            let outputs = [daylight];
            let context = Context {
                time: 0.0,
                clock: at(hour),
                observation: Observation::new(&roles, &outputs),
                reward: None,
                measures: None,
            };
            let actuation = policy.act(&context).unwrap();
            assert!((actuation.dimming.unwrap() - level).abs() < 1e-12, "{hour}:00, {daylight} lux");
        }
    }

    #[test]
    fn office_hours_are_weekdays_eight_to_six() {
        let at = |d, h, m| NaiveDate::from_ymd_opt(2017, 1, d).unwrap().and_hms_opt(h, m, 0).unwrap();
        let hours = OfficeHours::default();
        // 2 January 2017 was a Monday, 1 January a Sunday.
        let cases = [
            (at(2, 8, 0), true),
            (at(2, 7, 45), false),
            (at(2, 17, 45), true),
            (at(2, 18, 0), false),
            (at(1, 12, 0), false),
        ];
        for (clock, open) in cases {
            assert_eq!(hours.contains(clock), open, "{clock}");
        }
    }
}
