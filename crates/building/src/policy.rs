//! Policies: what decides the actuation each step, given the building's
//! view of the exchange. The agent crates implement [`Policy`] too.

use chrono::{Datelike, NaiveDateTime, Timelike, Weekday};

use octopus_control::{ControlError, Controller, Layout, Step};

use crate::actions::Actuation;
use crate::observation::Observation;
use crate::reward::{RewardTerms, StepMeasures};
use crate::roles::{Actuator, RoleMap};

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

#[cfg(test)]
mod tests {
    use super::*;
    use chrono::NaiveDate;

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
