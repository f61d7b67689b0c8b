//! The boundary between the co-simulation server and whatever decides the
//! building's inputs.
//!
//! The server speaks to a [`Controller`] and never learns which one it is:
//! a fixed schedule, a rule book, or a neural agent in another crate. This
//! crate depends on neither tokio nor tch, so a policy can be written and
//! tested without either.

use std::fmt;

/// What a controller is told before the first step: the names of the values
/// it will receive and of those it must produce, in wire order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Layout {
    /// One name per input the controller sets (the schedule it drives).
    pub inputs: Vec<String>,
    /// One name per output EnergyPlus reports (`KEY:Variable Name`).
    pub outputs: Vec<String>,
}

/// One exchange: what EnergyPlus reported for the step that ended at `time`.
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// Seconds since the start of the run period. The exchange at 0 carries
    /// the last warm-up step; the decision applies to `[time, time + Δt]`.
    pub time: f64,
    /// How many exchanges came before this one in the session.
    pub index: u64,
    /// The outputs, in [`Layout::outputs`] order.
    pub outputs: &'a [f64],
}

/// Why a session ended, as the controller is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionEnd {
    /// EnergyPlus reached the end of the run period (a truncation, for a
    /// learner: the building goes on).
    Finished,
    /// The session failed; the last decision was not necessarily applied.
    Failed,
}

/// A policy driving the building's inputs.
pub trait Controller: Send {
    /// Called once per session, before the first [`Controller::decide`].
    fn start(&mut self, layout: &Layout) -> Result<(), ControlError> {
        let _ = layout;
        Ok(())
    }

    /// Fills `inputs` (one slot per [`Layout::inputs`]) with the values to
    /// apply from `step.time` on. The server checks them before sending:
    /// a non-finite value ends the session, an out-of-range one is clamped.
    fn decide(&mut self, step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError>;

    /// Called once when the session ends, however it ends.
    fn finish(&mut self, end: SessionEnd) {
        let _ = end;
    }

    /// Whether whoever drives the run wants it ended now (a Ctrl-C in the
    /// Python caller). A transport that blocks while it waits for
    /// EnergyPlus asks this as it waits, so that a stalled EnergyPlus
    /// cannot hold the caller up to the read timeout.
    fn cancelled(&self) -> bool {
        false
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn start(&mut self, layout: &Layout) -> Result<(), ControlError> {
        (**self).start(layout)
    }
    fn decide(&mut self, step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError> {
        (**self).decide(step, inputs)
    }
    fn finish(&mut self, end: SessionEnd) {
        (**self).finish(end)
    }
    fn cancelled(&self) -> bool {
        (**self).cancelled()
    }
}

/// A controller's failure, carried to the server's log and the session's end.
#[derive(Debug)]
pub struct ControlError(Box<dyn std::error::Error + Send + Sync>);

impl ControlError {
    pub fn new(reason: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> ControlError {
        ControlError(reason.into())
    }
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for ControlError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Sends the same values every step.
#[derive(Debug, Clone, PartialEq)]
pub struct Fixed {
    values: Vec<f64>,
}

impl Fixed {
    pub fn new(values: Vec<f64>) -> Fixed {
        Fixed { values }
    }
}

impl Controller for Fixed {
    fn start(&mut self, layout: &Layout) -> Result<(), ControlError> {
        check_arity("fixed", self.values.len(), layout)
    }

    fn decide(&mut self, _step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError> {
        inputs.copy_from_slice(&self.values);
        Ok(())
    }
}

/// Night setback: one set of values during occupied hours of every day and
/// another outside them. Deterministic in time alone, which makes it the
/// reference controller for recorded traces.
#[derive(Debug, Clone, PartialEq)]
pub struct Setback {
    pub occupied: Vec<f64>,
    pub unoccupied: Vec<f64>,
    /// Hours of the day `[start, end)` that count as occupied.
    pub occupied_hours: (f64, f64),
}

impl Setback {
    /// Office hours for a heating and a cooling setpoint: 21/24 °C from 7 to
    /// 19 h, set back to 15/30 °C outside them. The traces under `tests/`
    /// were recorded with it.
    pub fn office_default() -> Setback {
        Setback { occupied: vec![21.0, 24.0], unoccupied: vec![15.0, 30.0], occupied_hours: (7.0, 19.0) }
    }
}

impl Controller for Setback {
    fn start(&mut self, layout: &Layout) -> Result<(), ControlError> {
        check_arity("setback (occupied)", self.occupied.len(), layout)?;
        check_arity("setback (unoccupied)", self.unoccupied.len(), layout)
    }

    fn decide(&mut self, step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError> {
        let hour = (step.time / 3600.0).rem_euclid(24.0);
        let (start, end) = self.occupied_hours;
        let values = if hour >= start && hour < end { &self.occupied } else { &self.unoccupied };
        inputs.copy_from_slice(values);
        Ok(())
    }
}

fn check_arity(what: &str, given: usize, layout: &Layout) -> Result<(), ControlError> {
    if given == layout.inputs.len() {
        Ok(())
    } else {
        Err(ControlError::new(format!(
            "{what} controller has {given} values but the building takes {} inputs ({})",
            layout.inputs.len(),
            layout.inputs.join(", ")
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(inputs: &[&str]) -> Layout {
        Layout { inputs: inputs.iter().map(|s| s.to_string()).collect(), outputs: vec![] }
    }

    #[test]
    fn setback_switches_on_the_hour_of_day() {
        let mut controller =
            Setback { occupied: vec![21.0, 24.0], unoccupied: vec![15.0, 30.0], occupied_hours: (7.0, 19.0) };
        controller.start(&layout(&["heat", "cool"])).unwrap();
        let cases = [
            (0.0, [15.0, 30.0]),
            (7.0 * 3600.0 - 1.0, [15.0, 30.0]),
            (7.0 * 3600.0, [21.0, 24.0]),
            (18.75 * 3600.0, [21.0, 24.0]),
            (19.0 * 3600.0, [15.0, 30.0]),
            (24.0 * 3600.0 + 8.0 * 3600.0, [21.0, 24.0]),
        ];
        for (time, expected) in cases {
            let mut inputs = [0.0; 2];
            controller.decide(&Step { time, index: 0, outputs: &[] }, &mut inputs).unwrap();
            assert_eq!(inputs, expected, "at {time} s");
        }
    }

    #[test]
    fn a_controller_with_the_wrong_number_of_values_refuses_to_start() {
        let error = Fixed::new(vec![20.0]).start(&layout(&["heat", "cool"])).unwrap_err();
        assert_eq!(error.to_string(), "fixed controller has 1 values but the building takes 2 inputs (heat, cool)");
    }
}
