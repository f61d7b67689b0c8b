//! Policies that wrap another: some actuators held at fixed values, or one
//! of the rules put on a controller that is not an agent (`--set`,
//! `--window-lockout`, `--heating-setback`, `--daylight-dimming`).

use octopus_control::ControlError;

use crate::actions::Actuation;
use crate::policy::{Context, OfficeHours, Policy};
use crate::rules::{DaylightDimming, DaylightReading, HeatingSetback, WindowGuard};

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
    use crate::policy::RuleBased;
    use crate::roles::{sensing, RoleMap, Sensor};
    use crate::rules::WindowLockout;
    use crate::Observation;
    use chrono::NaiveDate;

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
}
