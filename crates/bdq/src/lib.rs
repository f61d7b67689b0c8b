//! The Octopus agents on libtorch (`tch`): the Branching Dueling Q-Network
//! ([`bdq`]) and, as a one-branch instance of it, the dueling double DQN
//! baseline. [`policy`] makes an agent a building `Policy`; [`checkpoint`]
//! saves and restores it.

pub mod bdq;
pub mod checkpoint;
pub mod policy;

pub use bdq::{Actor, Agent, Exploration, Hyperparameters, LearnStats, Network, Transition};
pub use checkpoint::{CheckpointError, CheckpointState};
pub use policy::{AgentPolicy, EpisodeStats};
