//! The co-simulation server: it listens for EnergyPlus, runs the lock-step
//! exchange with a [`octopus_control::Controller`], and spawns and watches
//! EnergyPlus itself when asked to.
//!
//! - [`connection`] owns a socket and yields framed lines.
//! - [`session`] is the lock-step loop over one connection.
//! - [`energyplus`] finds EnergyPlus, prepares a run directory and runs it.
//! - [`preprocess`] runs its ExpandObjects and ConvertInputFormat on a model.
//! - [`api`] runs EnergyPlus through its C API instead, in a worker process.
//! - [`affinity`] pins threads to CPUs, and measures whether that pays.
//! - [`trace`] records and reads the lines a session exchanged.
//! - [`replay`] plays a trace back to a server, without EnergyPlus.
//!
//! Sessions share nothing: each has its own listener, port, directory and
//! controller, so many can run at once on one runtime.

pub mod affinity;
pub mod api;
pub mod bcvtb_home;
pub mod connection;
pub mod energyplus;
pub mod preprocess;
pub mod replay;
pub mod session;
pub mod trace;

pub use energyplus::{error_chain, EnergyPlus, ModelInput, RunError, RunPlan, RunReport, Version, Wiring};
pub use session::{InputSpec, SessionError, SessionErrorKind, SessionOptions, SessionSpec, SessionSummary};
