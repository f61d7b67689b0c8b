//! The building as a controller sees it.
//!
//! - [`roles`]: what each exchanged value means ([`Actuator`], [`Sensor`])
//!   and a building's map from roles to wire order.
//! - [`actions`]: the actuation a policy returns, and the agent's branched
//!   discrete action space (H, L, B, W).
//! - [`observation`]: reading an exchange by role; the normalised state vector.
//! - [`reward`]: the OCTOPUS reward, the comfort ranges and the paper's metrics.
//! - [`policy`]: the [`Policy`] trait, the rule-based baseline and fixed actions.
//! - [`wrappers`]: policies that wrap another (held values, a rule put on it).
//! - [`rules`]: the [`Rules`] around an agent's choices, one checked value,
//!   and [`AgentRules`], which applies them.
//! - [`kpi`]: BOPTEST's core KPIs of a run ([`Kpis`]) and what they measure
//!   against ([`KpiSite`]: comfort bands, tariff, floor area).
//! - [`controller`]: [`BuildingController`], which makes any policy a
//!   wire-level `octopus_control::Controller`.
//!
//! No tokio, no tch: policies that need libtorch implement [`Policy`] in
//! their own crate.

pub mod actions;
pub mod controller;
pub mod kpi;
pub mod observation;
pub mod policy;
pub mod reward;
pub mod roles;
pub mod rules;
pub mod wrappers;

pub use actions::{ActionConfig, ActionSpace, Actuation, Branch, Levels};
pub use controller::{measure, BuildingController, BuildingSetup, StepRecord};
pub use kpi::{ComfortBands, KpiSettingError, KpiSite, KpiStep, Kpis, Tariff, ZoneKpis, ZoneReading};
pub use observation::{state_items, HourlyTemperature, Observation, StateEncoder, StateError, StateItem};
pub use policy::{Context, FixedPolicy, InWireOrder, OfficeHours, Policy, RuleBased, RuleBasedSetback};
pub use reward::{
    AreaWeighted, ComfortRanges, ComfortStats, Metrics, RewardConfig, RewardTerms, StepMeasures, Summary, ZoneSummary,
};
pub use roles::{Actuator, ActuatorWire, Input, RoleMap, Sensor, SensorWire};
pub use rules::{
    rules_of_state, AgentRules, DaylightDimming, DaylightReading, HeatingSetback, PrevailingOutdoor, Rules, RulesError,
    WindowGuard, WindowLockout,
};
pub use wrappers::{CappedHeating, DaylightDimmed, Holding, LockedWindow};
