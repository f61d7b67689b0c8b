//! What each exchanged value means: the actuator and sensor roles, and the
//! map from roles to a building's wire order.

use std::fmt;

pub use octopus_bcvtb::config::Input;

/// A value the controller sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Actuator {
    HeatingSetpoint,
    CoolingSetpoint,
    Dimming,
    SlatAngle,
    WindowOpening,
}

impl Actuator {
    pub const ALL: [Actuator; 5] = [
        Actuator::HeatingSetpoint,
        Actuator::CoolingSetpoint,
        Actuator::Dimming,
        Actuator::SlatAngle,
        Actuator::WindowOpening,
    ];

    /// The role's name in mapping files and CSV headers.
    pub fn name(self) -> &'static str {
        match self {
            Actuator::HeatingSetpoint => "heating_setpoint",
            Actuator::CoolingSetpoint => "cooling_setpoint",
            Actuator::Dimming => "dimming",
            Actuator::SlatAngle => "slat_angle",
            Actuator::WindowOpening => "window_opening",
        }
    }

    pub fn from_name(name: &str) -> Option<Actuator> {
        Actuator::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// A value EnergyPlus reports. The first fifteen are the OCTOPUS paper's
/// state items; the rest feed the reward and the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Sensor {
    OutdoorTemperature,
    OutdoorHumidity,
    IndoorTemperature,
    IndoorHumidity,
    DiffuseSolar,
    DirectSolar,
    /// EnergyPlus reports the cosine of the solar incidence angle on the window.
    SolarIncidenceCosine,
    WindSpeed,
    WindDirection,
    Pmv,
    HeatingSetpoint,
    CoolingSetpoint,
    Dimming,
    WindowOpening,
    BlindAngle,
    Occupants,
    DaylightIlluminance,
    Co2,
    HeatingCoilEnergy,
    CoolingCoilEnergy,
    FanEnergy,
    LightsEnergy,
}

impl Sensor {
    /// The roles that are a building's total over several objects (a coil
    /// or fan per unit, a lights object per zone): each may be mapped with
    /// several keys, and reads as their sum. Every other role reads one
    /// object, but for the zonal ones.
    pub fn is_summed(self) -> bool {
        matches!(self, Sensor::HeatingCoilEnergy | Sensor::CoolingCoilEnergy | Sensor::FanEnergy | Sensor::LightsEnergy)
    }

    /// The roles a multi-zone mapping reads in each zone (PMV by each
    /// zone's people object, daylight by its daylighting control), a key
    /// per zone in
    /// the same order: the first key's zone is the one the observation,
    /// reward and rules read; the KPIs read every zone.
    pub fn is_zonal(self) -> bool {
        Sensor::ZONAL.contains(&self)
    }

    /// The zonal roles, in the order their keys name a mapping's zones
    /// (zone names first, then the people and daylighting objects').
    pub const ZONAL: [Sensor; 5] =
        [Sensor::IndoorTemperature, Sensor::Co2, Sensor::Occupants, Sensor::Pmv, Sensor::DaylightIlluminance];

    pub const ALL: [Sensor; 22] = [
        Sensor::OutdoorTemperature,
        Sensor::OutdoorHumidity,
        Sensor::IndoorTemperature,
        Sensor::IndoorHumidity,
        Sensor::DiffuseSolar,
        Sensor::DirectSolar,
        Sensor::SolarIncidenceCosine,
        Sensor::WindSpeed,
        Sensor::WindDirection,
        Sensor::Pmv,
        Sensor::HeatingSetpoint,
        Sensor::CoolingSetpoint,
        Sensor::Dimming,
        Sensor::WindowOpening,
        Sensor::BlindAngle,
        Sensor::Occupants,
        Sensor::DaylightIlluminance,
        Sensor::Co2,
        Sensor::HeatingCoilEnergy,
        Sensor::CoolingCoilEnergy,
        Sensor::FanEnergy,
        Sensor::LightsEnergy,
    ];

    /// The paper's fifteen state items, in its order: the first fifteen roles.
    pub const STATE: &'static [Sensor] = Sensor::ALL.split_at(15).0;

    /// The energy terms, all in joules per zone time step.
    pub const ENERGY: [Sensor; 4] =
        [Sensor::HeatingCoilEnergy, Sensor::CoolingCoilEnergy, Sensor::FanEnergy, Sensor::LightsEnergy];

    pub fn name(self) -> &'static str {
        match self {
            Sensor::OutdoorTemperature => "outdoor_temperature",
            Sensor::OutdoorHumidity => "outdoor_humidity",
            Sensor::IndoorTemperature => "indoor_temperature",
            Sensor::IndoorHumidity => "indoor_humidity",
            Sensor::DiffuseSolar => "diffuse_solar",
            Sensor::DirectSolar => "direct_solar",
            Sensor::SolarIncidenceCosine => "solar_incidence_cosine",
            Sensor::WindSpeed => "wind_speed",
            Sensor::WindDirection => "wind_direction",
            Sensor::Pmv => "pmv",
            Sensor::HeatingSetpoint => "heating_setpoint",
            Sensor::CoolingSetpoint => "cooling_setpoint",
            Sensor::Dimming => "dimming",
            Sensor::WindowOpening => "window_opening",
            Sensor::BlindAngle => "blind_angle",
            Sensor::Occupants => "occupants",
            Sensor::DaylightIlluminance => "daylight_illuminance",
            Sensor::Co2 => "co2",
            Sensor::HeatingCoilEnergy => "heating_coil_energy",
            Sensor::CoolingCoilEnergy => "cooling_coil_energy",
            Sensor::FanEnergy => "fan_energy",
            Sensor::LightsEnergy => "lights_energy",
        }
    }

    pub fn from_name(name: &str) -> Option<Sensor> {
        Sensor::ALL.into_iter().find(|s| s.name() == name)
    }
}

impl fmt::Display for Actuator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Sensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An actuator as wired in one building.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorWire {
    pub role: Actuator,
    /// The IDF schedule or EMS variable it drives.
    pub input: Input,
    pub min: f64,
    pub max: f64,
    /// Before the first exchange.
    pub initial: f64,
}

/// A sensor as wired in one building.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorWire {
    pub role: Sensor,
    pub key: String,
    pub variable: String,
}

/// A building's roles in wire order. Roles it lacks are absent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RoleMap {
    pub actuators: Vec<ActuatorWire>,
    pub sensors: Vec<SensorWire>,
}

/// A role map that cannot work.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RoleError {
    #[error("role {0} is mapped twice")]
    Duplicate(String),
    #[error("actuator {role} drives {input:?} twice")]
    SameInput { role: Actuator, input: String },
    #[error("actuator {role} drives several inputs with different ranges or initial values (one action, one range)")]
    SharedRange { role: Actuator },
    #[error(
        "sensor {role} reads one object, not several (the energy roles sum over keys; indoor_temperature, \
         occupants, pmv, daylight_illuminance and co2 read one per zone)"
    )]
    NotSummed { role: Sensor },
    #[error("sensor {role} names {keys} zones where {other} names {zones}: the zonal roles name the same zones, in one order")]
    ZoneCount { role: Sensor, keys: usize, other: Sensor, zones: usize },
    #[error("sensor {role} names the key {key:?} twice")]
    SameKey { role: Sensor, key: String },
    #[error("{role}: range [{min}, {max}] is empty or not finite")]
    BadRange { role: String, min: String, max: String },
    #[error("the building has no sensor for {needed}, which {why}")]
    Missing { needed: Sensor, why: &'static str },
}

impl RoleMap {
    /// Checks the map; `required` sensors must be present.
    pub fn validate(&self, required: &[(Sensor, &'static str)]) -> Result<(), RoleError> {
        let mut seen = std::collections::HashSet::new();
        for (index, wire) in self.actuators.iter().enumerate() {
            if !seen.insert((wire.role, wire.input.name().to_ascii_uppercase())) {
                return Err(RoleError::SameInput { role: wire.role, input: wire.input.name().to_owned() });
            }
            // A role that drives several inputs (one thermostat schedule
            // per zone) is one action: its wires sit side by side and
            // share one range.
            let first = &self.actuators[self.actuator_index(wire.role).expect("the wire's own role")];
            if (first.min, first.max, first.initial) != (wire.min, wire.max, wire.initial) {
                return Err(RoleError::SharedRange { role: wire.role });
            }
            if index > 0 && self.actuators[index - 1].role != wire.role && self.actuator_index(wire.role) != Some(index)
            {
                return Err(RoleError::Duplicate(wire.role.name().into()));
            }
            if !(wire.min.is_finite() && wire.max.is_finite() && wire.min <= wire.max) {
                return Err(RoleError::BadRange {
                    role: wire.role.name().into(),
                    min: wire.min.to_string(),
                    max: wire.max.to_string(),
                });
            }
        }
        let mut seen = std::collections::HashSet::new();
        for wire in &self.sensors {
            if !seen.insert((wire.role, wire.key.to_ascii_uppercase())) {
                return Err(RoleError::SameKey { role: wire.role, key: wire.key.clone() });
            }
            if !wire.role.is_summed() && !wire.role.is_zonal() && self.sensor_indices(wire.role).nth(1).is_some() {
                return Err(RoleError::NotSummed { role: wire.role });
            }
        }
        // A zonal role read in one zone reads the first; read in several,
        // it reads as many as every other zonal role read in several.
        let several: Vec<(Sensor, usize)> = Sensor::ZONAL
            .into_iter()
            .map(|role| (role, self.sensor_indices(role).count()))
            .filter(|&(_, keys)| keys > 1)
            .collect();
        if let (Some(&(other, zones)), Some(&(role, keys))) =
            (several.first(), several.iter().find(|(_, k)| *k != several[0].1))
        {
            return Err(RoleError::ZoneCount { role, keys, other, zones });
        }
        for &(needed, why) in required {
            if self.sensor_index(needed).is_none() {
                return Err(RoleError::Missing { needed, why });
            }
        }
        Ok(())
    }

    /// The zones a multi-zone mapping reads, by the keys of its zonal roles
    /// (the first of [`Sensor::ZONAL`] with most keys); one zone, or none,
    /// for most buildings.
    pub fn zones(&self) -> Vec<&str> {
        let mut best: Vec<&str> = Vec::new();
        for role in Sensor::ZONAL {
            let keys: Vec<&str> = self.sensor_indices(role).map(|i| self.sensors[i].key.as_str()).collect();
            if keys.len() > best.len() {
                best = keys;
            }
        }
        best
    }

    /// The wire of a role's first (for most roles, its only) object.
    pub fn sensor_index(&self, role: Sensor) -> Option<usize> {
        self.sensors.iter().position(|s| s.role == role)
    }

    /// The wires of every object a role reads, in wire order.
    pub fn sensor_indices(&self, role: Sensor) -> impl Iterator<Item = usize> + '_ {
        self.sensors.iter().enumerate().filter(move |(_, s)| s.role == role).map(|(i, _)| i)
    }

    /// A sensor's column name: its role's, with its key where the role
    /// reads several objects (`fan_energy[PSZ-AC:1_FAN]`).
    pub fn sensor_column(&self, index: usize) -> String {
        let wire = &self.sensors[index];
        if self.sensor_indices(wire.role).nth(1).is_some() {
            format!("{}[{}]", wire.role.name(), wire.key)
        } else {
            wire.role.name().to_owned()
        }
    }

    /// An input's column name: `action_` and its role's name, with the
    /// input where the role drives several (`action_heating_setpoint[HTGSETP_SCH]`).
    pub fn actuator_column(&self, index: usize) -> String {
        let wire = &self.actuators[index];
        if self.actuators.iter().filter(|a| a.role == wire.role).nth(1).is_some() {
            format!("action_{}[{}]", wire.role.name(), wire.input.name())
        } else {
            format!("action_{}", wire.role.name())
        }
    }

    pub fn actuator_index(&self, role: Actuator) -> Option<usize> {
        self.actuators.iter().position(|a| a.role == role)
    }

    /// The actions: one wire per actuator role, its first, in wire order.
    /// A role that drives several inputs is one action, whose value every
    /// input of the role takes.
    pub fn actions(&self) -> impl Iterator<Item = &ActuatorWire> + '_ {
        self.actuators.iter().enumerate().filter(move |(i, a)| self.actuator_index(a.role) == Some(*i)).map(|(_, a)| a)
    }

    pub fn has(&self, role: Actuator) -> bool {
        self.actuator_index(role).is_some()
    }
}

/// A building that reports these sensors, in this order, and takes no
/// input: what the policies' and rules' table tests read.
#[cfg(test)]
pub(crate) fn sensing(sensors: &[Sensor]) -> RoleMap {
    let wire = |&role| SensorWire { role, key: "K".into(), variable: "V".into() };
    RoleMap { actuators: vec![], sensors: sensors.iter().map(wire).collect() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Guards several keys per role: an energy role sums its objects, in
    /// wire order and column by key; any other role, or a key given twice,
    /// is refused.
    #[test]
    fn energy_roles_sum_over_keys_and_other_roles_read_one_object() {
        let wire = |role, key: &str| SensorWire { role, key: key.into(), variable: "V".into() };
        let fans = RoleMap {
            actuators: vec![],
            sensors: vec![
                wire(Sensor::IndoorTemperature, "CORE"),
                wire(Sensor::FanEnergy, "UNIT 1"),
                wire(Sensor::FanEnergy, "UNIT 2"),
            ],
        };
        assert_eq!(fans.validate(&[]), Ok(()));
        assert_eq!(fans.sensor_indices(Sensor::FanEnergy).collect::<Vec<_>>(), [1, 2]);
        assert_eq!(
            (0..3).map(|i| fans.sensor_column(i)).collect::<Vec<_>>(),
            ["indoor_temperature", "fan_energy[UNIT 1]", "fan_energy[UNIT 2]"]
        );
        let outputs = [21.5, 1000.0, 250.0];
        let observation = crate::Observation::new(&fans, &outputs);
        assert_eq!(observation.get(Sensor::FanEnergy), Some(1250.0));
        assert_eq!(observation.get(Sensor::IndoorTemperature), Some(21.5));
        assert_eq!(observation.get(Sensor::LightsEnergy), None);
        for (sensors, error) in [
            (
                vec![wire(Sensor::IndoorHumidity, "A"), wire(Sensor::IndoorHumidity, "B")],
                "sensor indoor_humidity reads one object, not several (the energy roles sum over keys; indoor_temperature, \
                 occupants, pmv, daylight_illuminance and co2 read one per zone)",
            ),
            (
                vec![wire(Sensor::FanEnergy, "Unit 1"), wire(Sensor::FanEnergy, "UNIT 1")],
                "sensor fan_energy names the key \"UNIT 1\" twice",
            ),
        ] {
            let map = RoleMap { actuators: vec![], sensors };
            assert_eq!(map.validate(&[]).unwrap_err().to_string(), error);
        }
    }

    /// Guards one action over several inputs (a thermostat schedule per
    /// zone): the role is one action, with one range, whose value every
    /// input takes; the same input twice, ranges that differ, or a role
    /// split around another are refused.
    #[test]
    fn an_actuator_role_may_drive_several_inputs_as_one_action() {
        let wire = |role, schedule: &str, max| ActuatorWire {
            role,
            input: Input::Schedule(schedule.into()),
            min: 10.0,
            max,
            initial: 20.0,
        };
        let shared = RoleMap {
            actuators: vec![
                wire(Actuator::HeatingSetpoint, "HTG CORE", 30.0),
                wire(Actuator::HeatingSetpoint, "HTG EAST", 30.0),
                wire(Actuator::CoolingSetpoint, "CLG", 30.0),
            ],
            sensors: vec![],
        };
        assert_eq!(shared.validate(&[]), Ok(()));
        assert_eq!(
            shared.actions().map(|a| a.role).collect::<Vec<_>>(),
            [Actuator::HeatingSetpoint, Actuator::CoolingSetpoint]
        );
        assert_eq!(
            (0..3).map(|i| shared.actuator_column(i)).collect::<Vec<_>>(),
            ["action_heating_setpoint[HTG CORE]", "action_heating_setpoint[HTG EAST]", "action_cooling_setpoint"]
        );
        for (actuators, error) in [
            (
                vec![wire(Actuator::HeatingSetpoint, "HTG", 30.0), wire(Actuator::HeatingSetpoint, "htg", 30.0)],
                "actuator heating_setpoint drives \"htg\" twice",
            ),
            (
                vec![wire(Actuator::HeatingSetpoint, "A", 30.0), wire(Actuator::HeatingSetpoint, "B", 25.0)],
                "actuator heating_setpoint drives several inputs with different ranges or initial values (one action, one range)",
            ),
            (
                vec![
                    wire(Actuator::HeatingSetpoint, "A", 30.0),
                    wire(Actuator::CoolingSetpoint, "C", 30.0),
                    wire(Actuator::HeatingSetpoint, "B", 30.0),
                ],
                "role heating_setpoint is mapped twice",
            ),
        ] {
            let map = RoleMap { actuators, sensors: vec![] };
            assert_eq!(map.validate(&[]).unwrap_err().to_string(), error);
        }
    }

    /// Guards multi-zone mappings: the zonal roles take a key per zone, in
    /// one order, the first the zone every per-step reader takes.
    #[test]
    fn zonal_roles_read_a_key_per_zone_and_agree_on_the_zones() {
        let wire = |role, key: &str| SensorWire { role, key: key.into(), variable: "V".into() };
        let zoned = RoleMap {
            actuators: vec![],
            sensors: vec![
                wire(Sensor::IndoorTemperature, "CORE"),
                wire(Sensor::IndoorTemperature, "EAST"),
                wire(Sensor::Occupants, "CORE"),
                wire(Sensor::Occupants, "EAST"),
                wire(Sensor::Co2, "CORE"),
            ],
        };
        assert_eq!(zoned.validate(&[]), Ok(()));
        assert_eq!(zoned.zones(), ["CORE", "EAST"]);
        let observation = crate::Observation::new(&zoned, &[21.0, 25.0, 3.0, 0.0, 600.0]);
        assert_eq!(observation.get(Sensor::IndoorTemperature), Some(21.0), "the first zone's");
        assert_eq!(zoned.sensor_column(1), "indoor_temperature[EAST]");
        let items = [crate::StateItem::Sensor(Sensor::IndoorTemperature), crate::StateItem::Occupied];
        let mut state = crate::StateEncoder::new(&zoned, &items, 0).expect("a zonal role is a state item");
        let clock = chrono::NaiveDate::from_ymd_opt(2017, 1, 9).unwrap().and_hms_opt(9, 0, 0).unwrap();
        assert_eq!(state.push(&observation, clock), [21.0 / 40.0, 1.0], "the first zone's, normalised");
        let uneven = RoleMap {
            actuators: vec![],
            sensors: vec![
                wire(Sensor::IndoorTemperature, "A"),
                wire(Sensor::IndoorTemperature, "B"),
                wire(Sensor::Co2, "A"),
                wire(Sensor::Co2, "B"),
                wire(Sensor::Co2, "C"),
            ],
        };
        assert_eq!(
            uneven.validate(&[]).unwrap_err().to_string(),
            "sensor co2 names 3 zones where indoor_temperature names 2: the zonal roles name the same zones, in one order"
        );
        assert_eq!(RoleMap::default().zones(), Vec::<&str>::new());
    }

    #[test]
    fn the_state_items_are_the_papers_fifteen() {
        // The paper's list (§IV-A): outdoor temperature and humidity, indoor
        // temperature and humidity, diffuse and direct solar radiation, the
        // solar incident angle, wind speed and direction, PMV, the heating
        // and cooling setpoints, the dimming level, the window opening and
        // the blind angle.
        use Sensor::*;
        let paper = [
            OutdoorTemperature,
            OutdoorHumidity,
            IndoorTemperature,
            IndoorHumidity,
            DiffuseSolar,
            DirectSolar,
            SolarIncidenceCosine,
            WindSpeed,
            WindDirection,
            Pmv,
            HeatingSetpoint,
            CoolingSetpoint,
            Dimming,
            WindowOpening,
            BlindAngle,
        ];
        assert_eq!(Sensor::STATE, paper);
    }

    #[test]
    fn role_names_round_trip() {
        for role in Actuator::ALL {
            assert_eq!(Actuator::from_name(role.name()), Some(role));
        }
        for role in Sensor::ALL {
            assert_eq!(Sensor::from_name(role.name()), Some(role));
        }
    }
}
