//! Reading one exchange by role, and the agent's normalised state vector.

use std::collections::VecDeque;

use chrono::{Datelike, NaiveDateTime, Timelike};

use crate::roles::{RoleMap, Sensor};

/// One exchange's outputs, readable by role.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    roles: &'a RoleMap,
    outputs: &'a [f64],
}

impl<'a> Observation<'a> {
    /// `outputs` in the wire order of `roles.sensors`.
    pub fn new(roles: &'a RoleMap, outputs: &'a [f64]) -> Observation<'a> {
        assert_eq!(roles.sensors.len(), outputs.len(), "one output per sensor, in wire order");
        Observation { roles, outputs }
    }

    /// What the building reports for `role`: its object's value, or for a
    /// summed role mapped to several objects, their sum.
    pub fn get(&self, role: Sensor) -> Option<f64> {
        if !role.is_summed() {
            return self.roles.sensor_index(role).map(|i| self.outputs[i]);
        }
        let mut wires = self.roles.sensor_indices(role);
        let first = self.outputs[wires.next()?];
        Some(wires.fold(first, |total, i| total + self.outputs[i]))
    }

    pub fn outputs(&self) -> &[f64] {
        self.outputs
    }
}

/// One value of the agent's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StateItem {
    /// A value EnergyPlus reports (the paper's fifteen, the occupant count,
    /// the desk's daylight or the CO2 concentration).
    Sensor(Sensor),
    /// 1 when someone is in the zone: comfort counts only then.
    Occupied,
    /// The time of day as a point on the unit circle, so that 23:45 and
    /// 0:00 are neighbours.
    HourSin,
    HourCos,
    /// 1 on Monday to Friday.
    Weekday,
    /// The weather file's dry-bulb temperature one hour ahead: a perfect
    /// one-hour forecast, as a building would get from a weather service.
    OutdoorTemperatureNextHour,
    /// Outdoor minus indoor air temperature: its sign says whether an open
    /// window cools or warms the room, which a network would otherwise have
    /// to learn from the two temperatures apart.
    OutdoorMinusIndoorTemperature,
}

impl StateItem {
    /// The items beyond the paper's fifteen, with their names.
    pub const EXTRA: [(StateItem, &'static str); 9] = [
        (StateItem::Sensor(Sensor::Occupants), "occupants"),
        (StateItem::Sensor(Sensor::DaylightIlluminance), "daylight_illuminance"),
        (StateItem::Sensor(Sensor::Co2), "co2"),
        (StateItem::Occupied, "occupied"),
        (StateItem::HourSin, "hour_sin"),
        (StateItem::HourCos, "hour_cos"),
        (StateItem::Weekday, "weekday"),
        (StateItem::OutdoorTemperatureNextHour, "outdoor_temperature_next_hour"),
        (StateItem::OutdoorMinusIndoorTemperature, "outdoor_minus_indoor_temperature"),
    ];

    /// The paper's fifteen state items.
    pub fn paper() -> Vec<StateItem> {
        Sensor::STATE.iter().map(|&s| StateItem::Sensor(s)).collect()
    }

    /// The name in `[training] state` and checkpoints: a sensor role's name,
    /// or one of [`StateItem::EXTRA`]'s.
    pub fn name(self) -> &'static str {
        match StateItem::EXTRA.iter().find(|(item, _)| *item == self) {
            Some((_, name)) => name,
            None => match self {
                StateItem::Sensor(sensor) => sensor.name(),
                _ => unreachable!("every item that is not a sensor is in EXTRA"),
            },
        }
    }

    /// A paper item's name or an extra's; None for anything else.
    pub fn from_name(name: &str) -> Option<StateItem> {
        StateItem::EXTRA
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(item, _)| *item)
            .or_else(|| Sensor::STATE.iter().find(|s| s.name() == name).map(|&s| StateItem::Sensor(s)))
    }

    /// Fixed min-max bounds, wide enough for any climate the project runs:
    /// temperatures in °C, humidity in %, solar in W/m², wind in m/s and
    /// degrees, setpoints in °C, the blind in degrees, fractions as they are.
    pub fn bounds(self) -> (f64, f64) {
        use Sensor::*;
        match self {
            StateItem::Sensor(sensor) => match sensor {
                OutdoorTemperature => (-30.0, 50.0),
                OutdoorHumidity | IndoorHumidity => (0.0, 100.0),
                IndoorTemperature => (0.0, 40.0),
                DiffuseSolar => (0.0, 600.0),
                DirectSolar => (0.0, 1100.0),
                WindSpeed => (0.0, 25.0),
                WindDirection => (0.0, 360.0),
                Pmv => (-3.0, 3.0),
                HeatingSetpoint | CoolingSetpoint => (10.0, 35.0),
                BlindAngle => (0.0, 180.0),
                Occupants => (0.0, 10.0),
                // Daylight at the desk above 2000 lux and CO2 above 2000 ppm
                // are far outside the comfort ranges; the state saturates.
                DaylightIlluminance | Co2 => (0.0, 2000.0),
                _ => (0.0, 1.0),
            },
            StateItem::HourSin | StateItem::HourCos => (-1.0, 1.0),
            StateItem::OutdoorTemperatureNextHour => (-30.0, 50.0),
            StateItem::OutdoorMinusIndoorTemperature => (-20.0, 20.0),
            StateItem::Occupied | StateItem::Weekday => (0.0, 1.0),
        }
    }
}

/// The weather file's hourly dry-bulb temperature over the year, for the
/// one-hour-ahead state item: value `i` is the hour ending at `i + 1` hours
/// after 1 January 0:00 (EPW order).
#[derive(Debug, Clone, PartialEq)]
pub struct HourlyTemperature(pub Vec<f64>);

impl HourlyTemperature {
    /// The temperature of the hour that contains `clock` + 1 h.
    pub fn next_hour(&self, clock: NaiveDateTime) -> Option<f64> {
        let ahead = clock + chrono::Duration::hours(1);
        let index = ahead.ordinal0() as usize * 24 + ahead.hour() as usize;
        (!self.0.is_empty()).then(|| self.0[index % self.0.len()])
    }
}

/// The agent's state: the chosen items the building has, for the current
/// step and the `history` steps before it, each normalised to [0, 1].
#[derive(Debug, Clone)]
pub struct StateEncoder {
    /// Each item with where to read it (a sensor's wire index) and its bounds.
    items: Vec<(StateItem, Option<usize>, f64, f64)>,
    history: usize,
    frames: VecDeque<Vec<f64>>,
    forecast: Option<HourlyTemperature>,
}

/// Why a state layout does not fit a building.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateError {
    #[error("unknown state item {0:?} (known: {known})", known = known_items())]
    Unknown(String),
    #[error("state item {0} needs the {1} sensor, which the building does not map")]
    NeedsSensor(&'static str, Sensor),
}

fn known_items() -> String {
    Sensor::STATE
        .iter()
        .map(|s| s.name())
        .chain(StateItem::EXTRA.iter().map(|(_, n)| *n))
        .collect::<Vec<_>>()
        .join(", ")
}

/// State items by name.
pub fn state_items(names: &[String]) -> Result<Vec<StateItem>, StateError> {
    names.iter().map(|n| StateItem::from_name(n).ok_or_else(|| StateError::Unknown(n.clone()))).collect()
}

impl StateEncoder {
    /// The items the building has, in the order given: a paper item whose
    /// sensor the building lacks is left out (the paper's state on a
    /// building without a blind has no blind angle); an extra item that
    /// needs a missing sensor is an error.
    pub fn new(roles: &RoleMap, items: &[StateItem], history: usize) -> Result<StateEncoder, StateError> {
        let mut chosen = Vec::new();
        for &item in items {
            let (low, high) = item.bounds();
            let index = match item {
                // A zonal role's item reads the first zone, as the reward
                // does. (No state item is an energy role, summed.)
                StateItem::Sensor(sensor) => match roles.sensor_index(sensor) {
                    Some(index) => Some(index),
                    None if Sensor::STATE.contains(&sensor) => continue,
                    None => return Err(StateError::NeedsSensor(item.name(), sensor)),
                },
                StateItem::Occupied => Some(
                    roles
                        .sensor_index(Sensor::Occupants)
                        .ok_or(StateError::NeedsSensor(item.name(), Sensor::Occupants))?,
                ),
                StateItem::OutdoorMinusIndoorTemperature => {
                    for sensor in [Sensor::OutdoorTemperature, Sensor::IndoorTemperature] {
                        roles.sensor_index(sensor).ok_or(StateError::NeedsSensor(item.name(), sensor))?;
                    }
                    None
                }
                _ => None,
            };
            chosen.push((item, index, low, high));
        }
        Ok(StateEncoder { items: chosen, history, frames: VecDeque::with_capacity(history + 1), forecast: None })
    }

    /// The items in the state, in order.
    pub fn items(&self) -> Vec<StateItem> {
        self.items.iter().map(|(item, ..)| *item).collect()
    }

    /// The length of the state vector.
    pub fn len(&self) -> usize {
        self.items.len() * (self.history + 1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// This episode's weather, for the one-hour-ahead item (without it the
    /// item reads the current outdoor temperature).
    pub fn set_forecast(&mut self, forecast: Option<HourlyTemperature>) {
        self.forecast = forecast;
    }

    /// Forgets the history (a new episode).
    pub fn reset(&mut self) {
        self.frames.clear();
    }

    /// Adds one exchange, at wall-clock `clock`, and returns the state, newest
    /// frame first. Before `history` steps have passed, the oldest frame
    /// stands in for the missing ones.
    pub fn push(&mut self, observation: &Observation<'_>, clock: NaiveDateTime) -> Vec<f64> {
        let hour = f64::from(clock.hour()) + f64::from(clock.minute()) / 60.0;
        let angle = std::f64::consts::TAU * hour / 24.0;
        let frame: Vec<f64> = self
            .items
            .iter()
            .map(|&(item, index, low, high)| {
                let raw = match item {
                    StateItem::Sensor(_) => observation.outputs()[index.expect("a sensor item has its index")],
                    StateItem::Occupied => f64::from(u8::from(observation.outputs()[index.expect("checked")] > 0.0)),
                    StateItem::HourSin => angle.sin(),
                    StateItem::HourCos => angle.cos(),
                    StateItem::Weekday => f64::from(u8::from(clock.weekday().num_days_from_monday() < 5)),
                    StateItem::OutdoorTemperatureNextHour => self
                        .forecast
                        .as_ref()
                        .and_then(|f| f.next_hour(clock))
                        .or_else(|| observation.get(Sensor::OutdoorTemperature))
                        .unwrap_or(0.0),
                    StateItem::OutdoorMinusIndoorTemperature => {
                        let temperature = |sensor| observation.get(sensor).expect("checked in new");
                        temperature(Sensor::OutdoorTemperature) - temperature(Sensor::IndoorTemperature)
                    }
                };
                ((raw - low) / (high - low)).clamp(0.0, 1.0)
            })
            .collect();
        if self.frames.len() == self.history + 1 {
            self.frames.pop_back();
        }
        self.frames.push_front(frame);
        let oldest = self.frames.back().expect("just pushed").clone();
        let mut state = Vec::with_capacity(self.len());
        for age in 0..=self.history {
            state.extend_from_slice(self.frames.get(age).unwrap_or(&oldest));
        }
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roles::SensorWire;
    use chrono::NaiveDate;

    fn roles(sensors: &[Sensor]) -> RoleMap {
        RoleMap {
            actuators: vec![],
            sensors: sensors.iter().map(|&role| SensorWire { role, key: "K".into(), variable: "V".into() }).collect(),
        }
    }

    fn at(day: u32, hour: u32, minute: u32) -> NaiveDateTime {
        NaiveDate::from_ymd_opt(2017, 1, day).unwrap().and_hms_opt(hour, minute, 0).unwrap()
    }

    #[test]
    fn normalises_with_fixed_bounds_and_clips() {
        let roles = roles(&[Sensor::Occupants, Sensor::OutdoorTemperature, Sensor::BlindAngle]);
        let mut encoder = StateEncoder::new(&roles, &StateItem::paper(), 0).unwrap();
        assert_eq!(encoder.len(), 2, "occupants are not one of the paper's items");
        let outputs = [3.0, 10.0, 270.0];
        assert_eq!(encoder.push(&Observation::new(&roles, &outputs), at(2, 12, 0)), [0.5, 1.0]);
    }

    #[test]
    fn stacks_history_newest_first() {
        let roles = roles(&[Sensor::Dimming]);
        let mut encoder = StateEncoder::new(&roles, &StateItem::paper(), 2).unwrap();
        let mut push = |v: f64| encoder.push(&Observation::new(&roles, &[v]), at(2, 12, 0));
        assert_eq!(push(0.1), [0.1, 0.1, 0.1]);
        assert_eq!(push(0.2), [0.2, 0.1, 0.1]);
        assert_eq!(push(0.3), [0.3, 0.2, 0.1]);
        assert_eq!(push(0.4), [0.4, 0.3, 0.2]);
        encoder.reset();
        assert_eq!(encoder.push(&Observation::new(&roles, &[0.5]), at(2, 12, 0)), [0.5, 0.5, 0.5]);
    }

    #[test]
    fn time_and_people_items() {
        let roles = roles(&[Sensor::OutdoorTemperature, Sensor::Occupants]);
        let names: Vec<String> =
            ["occupants", "occupied", "hour_sin", "hour_cos", "weekday", "outdoor_temperature_next_hour"]
                .map(String::from)
                .into();
        let mut encoder = StateEncoder::new(&roles, &state_items(&names).unwrap(), 0).unwrap();
        // The forecast: hour i of the year is 10 + i °C; an hour after
        // 2 January 5:30 is 6:30, in hour 24 + 6 = 30 (40 °C).
        encoder.set_forecast(Some(HourlyTemperature((0..8760).map(|i| 10.0 + i as f64).collect())));
        let cases = [
            // (clock, occupants, expected: occupants, occupied, sin, cos, weekday, next hour)
            (
                at(2, 5, 30),
                0.0,
                [
                    0.0,
                    0.0,
                    0.5 * (1.0 + (std::f64::consts::TAU * 5.5 / 24.0).sin()),
                    0.5 * (1.0 + (std::f64::consts::TAU * 5.5 / 24.0).cos()),
                    1.0,
                    0.875,
                ],
            ),
            // 1 January 2017 was a Sunday; 19:00 is hour 19 (29 °C).
            (at(1, 18, 0), 5.0, [0.5, 1.0, 0.0, 0.5, 0.0, 0.7375]),
            (at(2, 0, 0), 2.0, [0.2, 1.0, 0.5, 1.0, 1.0, 0.8125]),
        ];
        for (clock, people, expected) in cases {
            let state = encoder.push(&Observation::new(&roles, &[0.0, people]), clock);
            for (got, want) in state.iter().zip(expected) {
                assert!((got - want).abs() < 1e-9, "{clock}: {state:?} vs {expected:?}");
            }
        }
        encoder.set_forecast(Some(HourlyTemperature((0..8760).map(|i| if i == 30 { 10.0 } else { 0.0 }).collect())));
        let state = encoder.push(&Observation::new(&roles, &[0.0, 0.0]), at(2, 5, 30));
        assert!((state[5] - 40.0 / 80.0).abs() < 1e-12, "10 °C on the -30..50 scale: {}", state[5]);
    }

    #[test]
    fn outdoor_minus_indoor_is_signed_and_clipped() {
        let roles = roles(&[Sensor::IndoorTemperature, Sensor::OutdoorTemperature]);
        let items = state_items(&["outdoor_minus_indoor_temperature".into()]).unwrap();
        let mut encoder = StateEncoder::new(&roles, &items, 0).unwrap();
        // (indoor, outdoor, expected on the -20..20 scale)
        for (indoor, outdoor, expected) in
            [(24.0, 14.0, 0.25), (24.0, 34.0, 0.75), (22.0, 22.0, 0.5), (25.0, -10.0, 0.0)]
        {
            let state = encoder.push(&Observation::new(&roles, &[indoor, outdoor]), at(2, 12, 0));
            assert!((state[0] - expected).abs() < 1e-12, "{indoor} inside, {outdoor} outside: {state:?}");
        }
        let error = StateEncoder::new(&self::roles(&[Sensor::OutdoorTemperature]), &items, 0).unwrap_err();
        assert_eq!(
            error.to_string(),
            "state item outdoor_minus_indoor_temperature needs the indoor_temperature sensor, which the building does not map"
        );
    }

    #[test]
    fn unknown_or_unmapped_items_are_errors() {
        let error = state_items(&["hour".into()]).unwrap_err().to_string();
        assert!(error.starts_with("unknown state item \"hour\" (known: outdoor_temperature,"), "{error}");
        let roles = roles(&[Sensor::OutdoorTemperature]);
        let error = StateEncoder::new(&roles, &[StateItem::Occupied], 0).unwrap_err().to_string();
        assert_eq!(error, "state item occupied needs the occupants sensor, which the building does not map");
        for (item, name) in StateItem::EXTRA {
            assert_eq!(StateItem::from_name(name), Some(item));
            assert_eq!(item.name(), name);
        }
    }
}
