//! The rules around a learning agent's choices: what an energy code or a
//! mixed-mode building's controls impose whatever the agent asks. [`Rules`]
//! is the one value that says which apply, checked once when it is made and
//! stored as it is in `[training.rules]`, a checkpoint's state and the
//! Python environment's `rules`; [`AgentRules`] applies it, in one order.
//! The parts are here too: the window lockout with its outdoor history,
//! the heating setback and the daylight floor's reading.

use std::collections::VecDeque;

use chrono::NaiveDateTime;
use serde::{Deserialize, Serialize};

use octopus_control::ControlError;

use crate::actions::Actuation;
use crate::observation::Observation;
use crate::policy::{Context, OfficeHours, Policy, RuleBased, RuleBasedSetback};
use crate::roles::Sensor;

/// Which rules an agent acts under. A part that qualifies another is held
/// inside it (the window's margin, contact and heating season inside its
/// lockout), so it cannot be given alone; every value is checked by
/// [`Rules::new`], the one way to make one, deserialising included.
///
/// Written as `[training.rules]`:
///
/// ```toml
/// lights_shutoff = true
/// heating_setback_c = 16.67
/// daylight_floor_lux = 530
/// window = { lockout_c = 15, heating_margin_k = 1, contact_heating_c = 15, prevailing_c = 15 }
/// ```
///
/// Files written before the rules were one value name them flat, beside
/// the other keys of `[training]` or of a checkpoint's state
/// ([`Rules::FLAT_NAMES`]); those still read, with the same checks.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RulesForm")]
pub struct Rules {
    /// Lights off outside the baseline's office hours, as the automatic
    /// shutoff that energy codes require of offices (ASHRAE 90.1 §9.4.1.1).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    lights_shutoff: bool,
    /// The window closed while its lockout forbids opening it.
    #[serde(skip_serializing_if = "Option::is_none")]
    window: Option<WindowLockout>,
    /// The heating setpoint's cap outside the HVAC hours, °C ([`HeatingSetback`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    heating_setback_c: Option<f64>,
    /// Within office hours, the lights never below what keeps this many lux
    /// at the desk with the daylight measured there.
    #[serde(skip_serializing_if = "Option::is_none")]
    daylight_floor_lux: Option<f64>,
}

/// Why a set of rules cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RulesError {
    #[error("{name} must be {what}, not {value}")]
    NotA { name: &'static str, what: &'static str, value: f64 },
    #[error("{name} is a condition of the lockout: set window_lockout_c too")]
    WithoutLockout { name: &'static str },
    #[error("{name} and {flat} name the same rule: give one")]
    Twice { name: &'static str, flat: &'static str },
}

impl Rules {
    /// The names of the flat keys that files written before the rules were
    /// one value hold them under, beside the other keys of their table.
    pub const FLAT_NAMES: [&'static str; 7] = [
        "lights_scheduled_shutoff",
        "window_lockout_c",
        "window_lockout_heating_margin_k",
        "window_contact_heating_c",
        "window_lockout_prevailing_c",
        "heating_setback_c",
        "daylight_floor_lux",
    ];

    /// The rules, each value checked: temperatures and the margin finite,
    /// the daylight floor a finite illuminance not below zero.
    pub fn new(
        lights_shutoff: bool,
        window: Option<WindowLockout>,
        heating_setback_c: Option<f64>,
        daylight_floor_lux: Option<f64>,
    ) -> Result<Rules, RulesError> {
        let rules = Rules { lights_shutoff, window, heating_setback_c, daylight_floor_lux };
        for (name, value, what) in rules.values() {
            let Some(value) = value else { continue };
            let fine = value.is_finite() && (name != "daylight_floor_lux" || value >= 0.0);
            if !fine {
                return Err(RulesError::NotA { name, what, value });
            }
        }
        Ok(rules)
    }

    /// No rule: every choice of the agent's stands (the paper's agent).
    pub fn none() -> Rules {
        Rules::default()
    }

    pub fn lights_shutoff(&self) -> bool {
        self.lights_shutoff
    }

    pub fn window(&self) -> Option<&WindowLockout> {
        self.window.as_ref()
    }

    pub fn heating_setback(&self) -> Option<HeatingSetback> {
        self.heating_setback_c.map(HeatingSetback::with_cap)
    }

    pub fn daylight_floor_lux(&self) -> Option<f64> {
        self.daylight_floor_lux
    }

    /// Each numeric value by its name in `[training.rules]`, with what it
    /// must be; the lights' shutoff, a switch, is not among them.
    fn values(&self) -> [(&'static str, Option<f64>, &'static str); 6] {
        let window = self.window.as_ref();
        [
            ("window.lockout_c", window.map(|w| w.min_outdoor_c), "a temperature in °C"),
            ("window.heating_margin_k", window.and_then(|w| w.heating_margin_k), "a temperature difference in K"),
            ("window.contact_heating_c", window.and_then(|w| w.contact_heating_c), "a temperature in °C"),
            ("window.prevailing_c", window.and_then(|w| w.prevailing_min_c), "a temperature in °C"),
            ("heating_setback_c", self.heating_setback_c, "a temperature in °C"),
            ("daylight_floor_lux", self.daylight_floor_lux, "an illuminance in lux"),
        ]
    }

    /// Every rule's name in `[training.rules]` (the window's parts as
    /// `window.NAME`): what the Python environment's `rules` names too.
    pub fn names() -> Vec<&'static str> {
        std::iter::once("lights_shutoff").chain(Rules::none().values().map(|(name, ..)| name)).collect()
    }

    /// Where these rules and `other` differ: (name, this value, that
    /// value), values as written ("none" for a rule not given).
    pub fn differences(&self, other: &Rules) -> Vec<(&'static str, String, String)> {
        let shown = |value: Option<f64>| value.map_or_else(|| "none".to_owned(), |value| value.to_string());
        let mut differences = Vec::new();
        if self.lights_shutoff != other.lights_shutoff {
            differences.push(("lights_shutoff", self.lights_shutoff.to_string(), other.lights_shutoff.to_string()));
        }
        for ((name, this, _), (_, that, _)) in self.values().into_iter().zip(other.values()) {
            if this != that {
                differences.push((name, shown(this), shown(that)));
            }
        }
        differences
    }

    /// The rules, applied each step, for a model whose lights add
    /// `design_lux` at the desk at full output.
    pub fn agent_rules(&self, design_lux: f64) -> AgentRules {
        AgentRules {
            lights_scheduled_shutoff: self.lights_shutoff,
            heating_setback: self.heating_setback(),
            window_lockout: self.window.map(WindowGuard::new),
            daylight_floor: self.daylight_floor_lux.map(|target_lux| DaylightDimming { target_lux, design_lux }),
            ..AgentRules::default()
        }
    }
}

/// The rules that a checkpoint's state records: its `rules`, or in states
/// written before the rules were one value, its flat keys
/// ([`Rules::FLAT_NAMES`]) beside the others. Both at once is an error.
pub fn rules_of_state(state: &serde_json::Value) -> Result<Rules, serde_json::Error> {
    use serde::de::Error;
    let flat: serde_json::Map<String, serde_json::Value> = Rules::FLAT_NAMES
        .iter()
        .filter_map(|&name| state.get(name).map(|value| (name.to_owned(), value.clone())))
        .collect();
    match state.get("rules") {
        Some(_) if !flat.is_empty() => Err(serde_json::Error::custom(format!(
            "the state holds its rules twice: under rules and as {}",
            flat.keys().cloned().collect::<Vec<_>>().join(", ")
        ))),
        Some(rules) => Rules::deserialize(rules),
        None => Rules::deserialize(serde_json::Value::Object(flat)),
    }
}

/// What a table may write the rules as: nested (`lights_shutoff`,
/// `window`, …) or by the flat names of the files written before
/// ([`Rules::FLAT_NAMES`]), but not one rule both ways.
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RulesForm {
    lights_shutoff: Option<bool>,
    window: Option<WindowLockout>,
    heating_setback_c: Option<f64>,
    daylight_floor_lux: Option<f64>,
    lights_scheduled_shutoff: Option<bool>,
    window_lockout_c: Option<f64>,
    window_lockout_heating_margin_k: Option<f64>,
    window_contact_heating_c: Option<f64>,
    window_lockout_prevailing_c: Option<f64>,
}

impl TryFrom<RulesForm> for Rules {
    type Error = RulesError;

    fn try_from(form: RulesForm) -> Result<Rules, RulesError> {
        let lights_shutoff = match (form.lights_shutoff, form.lights_scheduled_shutoff) {
            (Some(_), Some(_)) => {
                return Err(RulesError::Twice { name: "lights_shutoff", flat: "lights_scheduled_shutoff" })
            }
            (nested, flat) => nested.or(flat).unwrap_or(false),
        };
        let conditions = [
            ("window_lockout_heating_margin_k", form.window_lockout_heating_margin_k),
            ("window_contact_heating_c", form.window_contact_heating_c),
            ("window_lockout_prevailing_c", form.window_lockout_prevailing_c),
        ];
        let window = match (form.window, form.window_lockout_c) {
            (Some(window), flat) => {
                let given = std::iter::once(("window_lockout_c", flat)).chain(conditions).find(|(_, v)| v.is_some());
                if let Some((flat, _)) = given {
                    return Err(RulesError::Twice { name: "window", flat });
                }
                Some(window)
            }
            (None, Some(min_outdoor_c)) => Some(WindowLockout {
                min_outdoor_c,
                heating_margin_k: form.window_lockout_heating_margin_k,
                contact_heating_c: form.window_contact_heating_c,
                prevailing_min_c: form.window_lockout_prevailing_c,
            }),
            (None, None) => {
                if let Some((name, _)) = conditions.into_iter().find(|(_, v)| v.is_some()) {
                    return Err(RulesError::WithoutLockout { name });
                }
                None
            }
        };
        Rules::new(lights_shutoff, window, form.heating_setback_c, form.daylight_floor_lux)
    }
}

/// The lockout of a mixed-mode building's natural ventilation: the window
/// may open only while the outdoor air is at least `min_outdoor_c` and
/// cooler than the room, when opening it can only cool what would otherwise
/// be cooled mechanically. Below that limit an opening adds heating load
/// (and draughts); above the room's temperature it adds cooling load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindowLockout {
    #[serde(rename = "lockout_c")]
    pub min_outdoor_c: f64,
    /// With it, the room must also be at least this much above the heating
    /// setpoint in effect: the window/HVAC interlock that keeps cool night
    /// air from switching the reheat on. Measured under DDQN-HVAC's
    /// setpoints in July, which keep the heating setpoint near the room's
    /// temperature at night, a window an eighth open on the lockout alone
    /// cost 12 % more energy in Chicago and saved 2.5 % in Merced; with a
    /// 1 K margin it saved 0.5 % and 6 %.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heating_margin_k: Option<f64>,
    /// With it, the window contact: while the window is open the heating
    /// setpoint drops to this (°C), as a room's HVAC goes to its protection
    /// setpoint when a window contact opens, so that the air let in to cool
    /// the room is not heated again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_heating_c: Option<f64>,
    /// With it, the heating season's lockout: the window stays closed while
    /// the prevailing outdoor temperature (the mean of the last 24 hours'
    /// readings, [`PrevailingOutdoor`]) is under this (°C). A mild winter
    /// afternoon passes the one-step conditions, but under the contact the
    /// opening then lets the room cool past comfort: under DDQN-HVAC's
    /// setpoints in Merced's January a window an eighth open on the lockout
    /// and contact took the PMV violation from 0.5 % to 6.7 %.
    #[serde(default, skip_serializing_if = "Option::is_none", rename = "prevailing_c")]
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

/// "the window stays closed below 15 °C outdoors and whenever outdoors is
/// not cooler, …": what training says of the lockout.
impl std::fmt::Display for WindowLockout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the window stays closed below {} °C outdoors and whenever outdoors is not cooler",
            self.min_outdoor_c
        )?;
        if let Some(c) = self.prevailing_min_c {
            write!(f, ", or while the last 24 hours' mean outdoor temperature is under {c} °C")?;
        }
        if let Some(k) = self.heating_margin_k {
            write!(f, ", or while the room is less than {k} K above the heating setpoint")?;
        }
        if let Some(c) = self.contact_heating_c {
            write!(f, "; while it is open the heating setpoint is at most {c} °C")?;
        }
        Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::FixedPolicy;
    use crate::roles::{sensing, RoleMap};
    use crate::wrappers::CappedHeating;
    use chrono::NaiveDate;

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

    fn rules(text: &str) -> Result<Rules, String> {
        toml::from_str::<Rules>(text).map_err(|e| e.message().to_owned())
    }

    #[test]
    fn the_nested_and_the_flat_forms_read_as_the_same_rules() {
        let lockout = WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: Some(1.0),
            contact_heating_c: None,
            prevailing_min_c: Some(15.0),
        };
        let expected = Rules::new(true, Some(lockout), Some(16.67), Some(530.0)).unwrap();
        let nested = "lights_shutoff = true\nheating_setback_c = 16.67\ndaylight_floor_lux = 530\n\
                      window = { lockout_c = 15, heating_margin_k = 1, prevailing_c = 15 }\n";
        let flat = "lights_scheduled_shutoff = true\nheating_setback_c = 16.67\ndaylight_floor_lux = 530\n\
                    window_lockout_c = 15\nwindow_lockout_heating_margin_k = 1\nwindow_lockout_prevailing_c = 15\n";
        assert_eq!(rules(nested).unwrap(), expected);
        assert_eq!(rules(flat).unwrap(), expected);
        assert_eq!(rules("").unwrap(), Rules::none());
        // What is written is the nested form, and it reads back the same.
        let written = toml::to_string(&expected).unwrap();
        assert!(written.contains("lockout_c = 15.0") && !written.contains("window_lockout_c"), "{written}");
        assert_eq!(rules(&written).unwrap(), expected);
        let json = serde_json::to_string(&expected).unwrap();
        assert_eq!(serde_json::from_str::<Rules>(&json).unwrap(), expected);
    }

    #[test]
    fn rules_that_cannot_hold_are_refused_with_their_name() {
        let cases = [
            (
                "window_lockout_heating_margin_k = 1.0",
                "window_lockout_heating_margin_k is a condition of the lockout: set window_lockout_c too",
            ),
            (
                "window_contact_heating_c = 15.0",
                "window_contact_heating_c is a condition of the lockout: set window_lockout_c too",
            ),
            (
                "window_lockout_prevailing_c = 15.0",
                "window_lockout_prevailing_c is a condition of the lockout: set window_lockout_c too",
            ),
            ("window = { heating_margin_k = 1.0 }", "missing field `lockout_c`"),
            ("window = { lockout_c = 15, margin = 1.0 }", "unknown field `margin`"),
            ("daylight_floor_lux = -1.0", "daylight_floor_lux must be an illuminance in lux, not -1"),
            ("heating_setback_c = nan", "heating_setback_c must be a temperature in °C, not NaN"),
            ("window = { lockout_c = inf }", "window.lockout_c must be a temperature in °C, not inf"),
            (
                "window = { lockout_c = 15, heating_margin_k = nan }",
                "window.heating_margin_k must be a temperature difference in K, not NaN",
            ),
            (
                "lights_shutoff = true\nlights_scheduled_shutoff = true",
                "lights_shutoff and lights_scheduled_shutoff name the same rule: give one",
            ),
            (
                "window = { lockout_c = 15 }\nwindow_lockout_c = 15",
                "window and window_lockout_c name the same rule: give one",
            ),
            (
                "window = { lockout_c = 15 }\nwindow_contact_heating_c = 15",
                "window and window_contact_heating_c name the same rule: give one",
            ),
            ("window_lockout = 15", "unknown field `window_lockout`"),
        ];
        for (text, expected) in cases {
            let error = rules(text).unwrap_err();
            assert!(error.contains(expected), "{text}: {error}");
        }
        let error = Rules::new(false, None, None, Some(f64::NAN)).unwrap_err();
        assert_eq!(error.to_string(), "daylight_floor_lux must be an illuminance in lux, not NaN");
    }

    #[test]
    fn every_rule_is_named_once_as_it_is_written() {
        let lockout = WindowLockout {
            min_outdoor_c: 1.0,
            heating_margin_k: Some(1.0),
            contact_heating_c: Some(1.0),
            prevailing_min_c: Some(1.0),
        };
        let every = Rules::new(true, Some(lockout), Some(1.0), Some(1.0)).unwrap();
        let serde_json::Value::Object(written) = serde_json::to_value(&every).unwrap() else { panic!("a table") };
        let mut names = Vec::new();
        for (name, value) in written {
            match value {
                serde_json::Value::Object(parts) => names.extend(parts.keys().map(|part| format!("{name}.{part}"))),
                _ => names.push(name),
            }
        }
        let mut expected: Vec<String> = Rules::names().into_iter().map(str::to_owned).collect();
        names.sort();
        expected.sort();
        assert_eq!(names, expected);
        // The flat names of the old files are each one rule's.
        for flat in Rules::FLAT_NAMES {
            let value = if flat == "lights_scheduled_shutoff" { "true" } else { "1.0" };
            let text = if flat.starts_with("window_") && flat != "window_lockout_c" {
                format!("window_lockout_c = 1.0\n{flat} = {value}")
            } else {
                format!("{flat} = {value}")
            };
            assert_ne!(rules(&text).unwrap(), Rules::none(), "{flat}");
        }
    }

    #[test]
    fn a_state_holds_its_rules_under_rules_or_flat_as_states_written_before() {
        let capped = Rules::new(true, None, Some(16.67), None).unwrap();
        let new = serde_json::json!({ "kind": "bdq", "rules": { "lights_shutoff": true, "heating_setback_c": 16.67 } });
        let old = serde_json::json!({ "kind": "bdq", "lights_scheduled_shutoff": true, "heating_setback_c": 16.67 });
        assert_eq!(rules_of_state(&new).unwrap(), capped);
        assert_eq!(rules_of_state(&old).unwrap(), capped);
        assert_eq!(rules_of_state(&serde_json::json!({ "kind": "bdq" })).unwrap(), Rules::none());
        let both = serde_json::json!({ "rules": {}, "heating_setback_c": 16.67 });
        assert!(rules_of_state(&both).unwrap_err().to_string().contains("twice"));
    }

    #[test]
    fn differences_name_each_rule_that_differs_with_both_values() {
        let capped = Rules::new(true, None, Some(16.67), None).unwrap();
        assert!(capped.differences(&capped).is_empty());
        assert_eq!(
            capped.differences(&Rules::none()),
            [
                ("lights_shutoff", "true".to_owned(), "false".to_owned()),
                ("heating_setback_c", "16.67".to_owned(), "none".to_owned()),
            ]
        );
    }
}
