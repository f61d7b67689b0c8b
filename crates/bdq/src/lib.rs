//! The Octopus agents on libtorch (`tch`): the Branching Dueling Q-Network
//! ([`bdq`]) and, as a one-branch instance of it, the dueling double DQN
//! baseline. [`policy`] makes an agent a building `Policy`.

pub mod bdq;
pub mod policy;

pub use bdq::{Agent, Exploration, Hyperparameters, LearnStats, Network, Transition};
