//! Reading one exchange by role, and the agent's normalised state vector.

use std::collections::VecDeque;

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
        debug_assert_eq!(roles.sensors.len(), outputs.len());
        Observation { roles, outputs }
    }

    pub fn get(&self, role: Sensor) -> Option<f64> {
        self.roles.sensor_index(role).map(|i| self.outputs[i])
    }

    pub fn outputs(&self) -> &[f64] {
        self.outputs
    }
}

/// Fixed min-max bounds of each state item, for normalising to [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct StateBounds(pub Vec<(Sensor, f64, f64)>);

impl Default for StateBounds {
    /// Wide enough for any climate the project runs: temperatures in °C,
    /// humidity in %, solar in W/m², wind in m/s and degrees, setpoints in °C,
    /// the blind in degrees, dimming and window as fractions.
    fn default() -> StateBounds {
        use Sensor::*;
        StateBounds(vec![
            (OutdoorTemperature, -30.0, 50.0),
            (OutdoorHumidity, 0.0, 100.0),
            (IndoorTemperature, 0.0, 40.0),
            (IndoorHumidity, 0.0, 100.0),
            (DiffuseSolar, 0.0, 600.0),
            (DirectSolar, 0.0, 1100.0),
            (SolarIncidenceCosine, 0.0, 1.0),
            (WindSpeed, 0.0, 25.0),
            (WindDirection, 0.0, 360.0),
            (Pmv, -3.0, 3.0),
            (HeatingSetpoint, 10.0, 35.0),
            (CoolingSetpoint, 10.0, 35.0),
            (Dimming, 0.0, 1.0),
            (WindowOpening, 0.0, 1.0),
            (BlindAngle, 0.0, 180.0),
        ])
    }
}

/// The agent's state: the state items the building has, for the current
/// step and the `history` steps before it, each normalised to [0, 1].
#[derive(Debug, Clone)]
pub struct StateEncoder {
    items: Vec<(usize, f64, f64)>,
    history: usize,
    frames: VecDeque<Vec<f64>>,
}

impl StateEncoder {
    pub fn new(roles: &RoleMap, bounds: &StateBounds, history: usize) -> StateEncoder {
        let items = bounds
            .0
            .iter()
            .filter_map(|&(sensor, low, high)| roles.sensor_index(sensor).map(|i| (i, low, high)))
            .collect();
        StateEncoder { items, history, frames: VecDeque::with_capacity(history + 1) }
    }

    /// The length of the state vector.
    pub fn len(&self) -> usize {
        self.items.len() * (self.history + 1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Forgets the history (a new episode).
    pub fn reset(&mut self) {
        self.frames.clear();
    }

    /// Adds one exchange and returns the state, newest frame first. Before
    /// `history` steps have passed, the oldest frame stands in for the missing ones.
    pub fn push(&mut self, observation: &Observation<'_>) -> Vec<f64> {
        let frame: Vec<f64> = self
            .items
            .iter()
            .map(|&(index, low, high)| ((observation.outputs()[index] - low) / (high - low)).clamp(0.0, 1.0))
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

    fn roles(sensors: &[Sensor]) -> RoleMap {
        RoleMap {
            actuators: vec![],
            sensors: sensors.iter().map(|&role| SensorWire { role, key: "K".into(), variable: "V".into() }).collect(),
        }
    }

    #[test]
    fn normalises_with_fixed_bounds_and_clips() {
        let roles = roles(&[Sensor::Occupants, Sensor::OutdoorTemperature, Sensor::BlindAngle]);
        let mut encoder = StateEncoder::new(&roles, &StateBounds::default(), 0);
        assert_eq!(encoder.len(), 2, "occupants are not a state item");
        let outputs = [3.0, 10.0, 270.0];
        assert_eq!(encoder.push(&Observation::new(&roles, &outputs)), [0.5, 1.0]);
    }

    #[test]
    fn stacks_history_newest_first() {
        let roles = roles(&[Sensor::Dimming]);
        let mut encoder = StateEncoder::new(&roles, &StateBounds::default(), 2);
        assert_eq!(encoder.push(&Observation::new(&roles, &[0.1])), [0.1, 0.1, 0.1]);
        assert_eq!(encoder.push(&Observation::new(&roles, &[0.2])), [0.2, 0.1, 0.1]);
        assert_eq!(encoder.push(&Observation::new(&roles, &[0.3])), [0.3, 0.2, 0.1]);
        assert_eq!(encoder.push(&Observation::new(&roles, &[0.4])), [0.4, 0.3, 0.2]);
        encoder.reset();
        assert_eq!(encoder.push(&Observation::new(&roles, &[0.5])), [0.5, 0.5, 0.5]);
    }
}
