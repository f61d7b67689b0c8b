//! The environment core: what every way of running a building shares.
//!
//! - [`config`]: the run file (`octopus.toml`) and the model description,
//!   as serde types checked when read;
//! - [`simulation`]: the one co-simulation every command runs (the model
//!   made controllable, the transport chosen, the policy from the config);
//! - [`env`]: that co-simulation one step at a time, for the Python front;
//! - [`report`]: what a run leaves behind (`summary.json`, `steps.csv`);
//! - [`trace_context`] and [`models`]: a trace's recorded context, and the
//!   bundled models by name.
//!
//! It holds no command line (the `clap` feature only derives the choice
//! enums' values for the `octopus` command) and no study report
//! (`octopus-results`), so that the Python front links neither.

pub mod config;
pub mod env;
pub mod models;
pub mod report;
pub mod simulation;
pub mod trace_context;

pub use env::{Env, EnvConfig, EnvError};
pub use simulation::{execute, prepare, simulate, Outcome, Prepared, Simulation};
