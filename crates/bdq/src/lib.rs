//! The Octopus agents on libtorch (`tch`): the Branching Dueling Q-Network
//! ([`bdq`]) and, as a one-branch instance of it, the dueling double DQN
//! baseline. [`policy`] makes an agent a building `Policy`; [`checkpoint`]
//! saves and restores it; [`transitions`] keeps the replay buffer's
//! transitions in flat arrays.

pub mod bdq;
pub mod checkpoint;
pub mod policy;
pub mod transitions;

pub use bdq::{Actor, Agent, Exploration, Hyperparameters, LearnStats, Network, Transition};
pub use checkpoint::{CheckpointError, CheckpointState};
pub use policy::{AgentPolicy, EpisodeStats};
pub use transitions::TransitionSlots;

/// Sets libtorch's intra-op thread count for this process (what
/// `OMP_NUM_THREADS` sets at start), so that callers need no tch of their own.
pub fn set_libtorch_threads(threads: i32) {
    tch::set_num_threads(threads);
}
