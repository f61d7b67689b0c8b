//! What a controller decides each step, and the discrete action space of the
//! OCTOPUS agent: one branch per subsystem.

use crate::roles::{Actuator, RoleMap};

/// Values for the actuators a building has; `None` leaves an actuator at
/// its previous value (its initial value before the first step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuation {
    pub heating_setpoint: Option<f64>,
    pub cooling_setpoint: Option<f64>,
    pub dimming: Option<f64>,
    pub slat_angle: Option<f64>,
    pub window_opening: Option<f64>,
}

impl Actuation {
    /// Whether every value set is a number.
    pub fn is_finite(&self) -> bool {
        Actuator::ALL.iter().filter_map(|&role| self.get(role)).all(f64::is_finite)
    }

    pub fn get(&self, role: Actuator) -> Option<f64> {
        match role {
            Actuator::HeatingSetpoint => self.heating_setpoint,
            Actuator::CoolingSetpoint => self.cooling_setpoint,
            Actuator::Dimming => self.dimming,
            Actuator::SlatAngle => self.slat_angle,
            Actuator::WindowOpening => self.window_opening,
        }
    }

    pub fn set(&mut self, role: Actuator, value: f64) {
        let slot = match role {
            Actuator::HeatingSetpoint => &mut self.heating_setpoint,
            Actuator::CoolingSetpoint => &mut self.cooling_setpoint,
            Actuator::Dimming => &mut self.dimming,
            Actuator::SlatAngle => &mut self.slat_angle,
            Actuator::WindowOpening => &mut self.window_opening,
        };
        *slot = Some(value);
    }

    /// Sets every actuator `other` sets, keeping the rest.
    pub fn overlay(&mut self, other: &Actuation) {
        for role in Actuator::ALL {
            if let Some(value) = other.get(role) {
                self.set(role, value);
            }
        }
    }
}

/// One branch of the agent's action space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Branch {
    /// H: the zone temperature setpoint; heating and cooling setpoints
    /// follow from it with the deadband.
    Hvac,
    /// L: the dimming level.
    Lighting,
    /// B: the blind slat angle.
    Blind,
    /// W: the window opening fraction.
    Window,
}

impl Branch {
    pub const ALL: [Branch; 4] = [Branch::Hvac, Branch::Lighting, Branch::Blind, Branch::Window];

    pub fn name(self) -> &'static str {
        match self {
            Branch::Hvac => "hvac",
            Branch::Lighting => "lighting",
            Branch::Blind => "blind",
            Branch::Window => "window",
        }
    }

    /// The branch of this name (`hvac`, `lighting`, `blind`, `window`).
    pub fn parse(name: &str) -> Option<Branch> {
        Branch::ALL.into_iter().find(|branch| branch.name() == name)
    }

    /// Forgets what this branch chose in `actuation`, so that whatever
    /// fills unset actuators (the rule book under an agent) decides them.
    pub fn unset(self, actuation: &mut Actuation) {
        match self {
            Branch::Hvac => (actuation.heating_setpoint, actuation.cooling_setpoint) = (None, None),
            Branch::Lighting => actuation.dimming = None,
            Branch::Blind => actuation.slat_angle = None,
            Branch::Window => actuation.window_opening = None,
        }
    }
}

/// An evenly spaced set of `count` values from `low` to `high`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Levels {
    pub count: usize,
    pub low: f64,
    pub high: f64,
}

impl Levels {
    pub fn value(&self, index: usize) -> f64 {
        assert!(index < self.count, "level {index} of {}", self.count);
        if self.count == 1 {
            return self.low;
        }
        self.low + (self.high - self.low) * index as f64 / (self.count - 1) as f64
    }

    /// The index of the level nearest to `value`.
    pub fn nearest(&self, value: f64) -> usize {
        if self.count == 1 || self.high == self.low {
            return 0;
        }
        let position = (value - self.low) / (self.high - self.low) * (self.count - 1) as f64;
        position.round().clamp(0.0, (self.count - 1) as f64) as usize
    }
}

/// The shape of the action space, with the paper's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionConfig {
    /// H: 66 setpoints from 15 to 31.25 °C, 0.25 °C apart.
    pub hvac: Levels,
    /// Heating setpoint = H − deadband / 2, cooling setpoint = H + deadband / 2.
    pub deadband: f64,
    /// L: 33 dimming levels from 0 to 1.
    pub lighting: Levels,
    /// B: 33 slat angles from 1 to 180° (180° is closed). Not from 0°: in
    /// EnergyPlus 25.2 exactly 0° lets in as much daylight as 45° while 1°
    /// lets in almost none (measured; see the office IDF), so the range
    /// stops short of that odd point.
    pub blind: Levels,
    /// W: 33 window opening fractions from 0 to 1.
    pub window: Levels,
    /// Which branches the agent controls (the paper's ablation: H; H+L;
    /// H+L+B; H+L+B+W). A branch needs its actuators in the building too.
    pub branches: [bool; 4],
}

impl Default for ActionConfig {
    fn default() -> ActionConfig {
        ActionConfig {
            hvac: Levels { count: 66, low: 15.0, high: 31.25 },
            deadband: 2.0,
            lighting: Levels { count: 33, low: 0.0, high: 1.0 },
            blind: Levels { count: 33, low: 1.0, high: 180.0 },
            window: Levels { count: 33, low: 0.0, high: 1.0 },
            branches: [true; 4],
        }
    }
}

impl ActionConfig {
    /// Levels per branch (hvac, lighting, blind, window): the paper's
    /// [66, 33, 33, 33] for the default.
    pub fn levels(&self) -> [usize; 4] {
        [self.hvac.count, self.lighting.count, self.blind.count, self.window.count]
    }
}

/// The branches a building and a configuration give the agent, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionSpace {
    pub config: ActionConfig,
    pub branches: Vec<(Branch, Levels)>,
}

impl ActionSpace {
    pub fn new(config: ActionConfig, roles: &RoleMap) -> ActionSpace {
        let candidates = [
            (Branch::Hvac, config.hvac, roles.has(Actuator::HeatingSetpoint) || roles.has(Actuator::CoolingSetpoint)),
            (Branch::Lighting, config.lighting, roles.has(Actuator::Dimming)),
            (Branch::Blind, config.blind, roles.has(Actuator::SlatAngle)),
            (Branch::Window, config.window, roles.has(Actuator::WindowOpening)),
        ];
        let branches = candidates
            .into_iter()
            .zip(config.branches)
            .filter(|((_, _, present), wanted)| *present && *wanted)
            .map(|((branch, levels, _), _)| (branch, levels))
            .collect();
        ActionSpace { config, branches }
    }

    /// Branch sizes, e.g. [66, 33, 33, 33].
    pub fn sizes(&self) -> Vec<usize> {
        self.branches.iter().map(|(_, levels)| levels.count).collect()
    }

    /// The number of joint actions (2,371,842 for the full building).
    pub fn joint_size(&self) -> u64 {
        self.branches.iter().map(|(_, levels)| levels.count as u64).product()
    }

    /// The actuation for one index per branch; branches not controlled leave
    /// their actuators unset.
    pub fn actuation(&self, indices: &[usize]) -> Actuation {
        assert_eq!(indices.len(), self.branches.len(), "one index per branch");
        let mut actuation = Actuation::default();
        for ((branch, levels), &index) in self.branches.iter().zip(indices) {
            let value = levels.value(index);
            match branch {
                Branch::Hvac => {
                    actuation.heating_setpoint = Some(value - self.config.deadband / 2.0);
                    actuation.cooling_setpoint = Some(value + self.config.deadband / 2.0);
                }
                Branch::Lighting => actuation.dimming = Some(value),
                Branch::Blind => actuation.slat_angle = Some(value),
                Branch::Window => actuation.window_opening = Some(value),
            }
        }
        actuation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roles::ActuatorWire;

    fn roles(actuators: &[Actuator]) -> RoleMap {
        RoleMap {
            actuators: actuators
                .iter()
                .map(|&role| ActuatorWire {
                    role,
                    input: crate::roles::Input::Schedule(role.name().into()),
                    min: 0.0,
                    max: 200.0,
                    initial: 0.0,
                })
                .collect(),
            sensors: vec![],
        }
    }

    #[test]
    fn the_full_building_has_the_papers_joint_action_count() {
        let space = ActionSpace::new(ActionConfig::default(), &roles(&Actuator::ALL));
        assert_eq!(space.sizes(), [66, 33, 33, 33]);
        assert_eq!(ActionConfig::default().levels(), [66, 33, 33, 33]);
        assert_eq!(space.joint_size(), 2_371_842);
    }

    #[test]
    fn levels_are_evenly_spaced_and_round_trip() {
        let config = ActionConfig::default();
        let cases = [
            (config.hvac, 0, 15.0),
            (config.hvac, 65, 31.25),
            (config.hvac, 24, 21.0),
            (config.blind, 32, 180.0),
            (config.blind, 0, 1.0),
            (config.blind, 16, 90.5),
        ];
        for (levels, index, value) in cases {
            assert_eq!(levels.value(index), value);
            assert_eq!(levels.nearest(value), index);
        }
        assert_eq!(config.hvac.nearest(-40.0), 0);
        assert_eq!(config.hvac.nearest(99.0), 65);
    }

    #[test]
    fn hvac_index_sets_both_setpoints_around_the_deadband() {
        let space = ActionSpace::new(ActionConfig::default(), &roles(&Actuator::ALL));
        let actuation = space.actuation(&[24, 32, 0, 16]);
        assert_eq!(actuation.heating_setpoint, Some(20.0));
        assert_eq!(actuation.cooling_setpoint, Some(22.0));
        assert_eq!(actuation.dimming, Some(1.0));
        assert_eq!(actuation.slat_angle, Some(1.0), "the lowest slat level is 1°, not the odd 0°");
        assert_eq!(actuation.window_opening, Some(0.5));
    }

    #[test]
    fn the_ablation_and_missing_actuators_drop_branches() {
        let hvac_only = ActionConfig { branches: [true, false, false, false], ..ActionConfig::default() };
        assert_eq!(ActionSpace::new(hvac_only, &roles(&Actuator::ALL)).sizes(), [66]);
        let no_blind =
            roles(&[Actuator::HeatingSetpoint, Actuator::CoolingSetpoint, Actuator::Dimming, Actuator::WindowOpening]);
        let space = ActionSpace::new(ActionConfig::default(), &no_blind);
        assert_eq!(
            space.branches.iter().map(|(b, _)| *b).collect::<Vec<_>>(),
            [Branch::Hvac, Branch::Lighting, Branch::Window]
        );
    }
}
