//! Branching Dueling Q-Network (Tavakoli, Pardo and Kormushev, "Action
//! Branching Architectures for Deep Reinforcement Learning", AAAI 2018,
//! arXiv 1711.08946), as the OCTOPUS paper uses it (Ding, Du and Cerpa,
//! BuildSys 2019, §IV-C), with prioritized replay (Schaul et al., ICLR 2016).
//!
//! Read top to bottom: the hyperparameters, the network, the target, the
//! loss, one learning step, and action selection.
//!
//! - **Network.** A shared trunk (two ReLU layers, 512 and 256 units) feeds a
//!   state-value head and one advantage branch per action dimension (one
//!   ReLU layer of 128 units each, then a linear output sized by the branch).
//!   Each branch's Q-values are `Q_d(s, a) = V(s) + A_d(s, a) − mean_a' A_d(s, a')`.
//!   Ours may give a branch a trunk of its own (`own_trunks`), which the
//!   paper's does not.
//! - **Target.** Double Q per branch, averaged over branches, the same for
//!   every branch: `y = r + γ^h · (1 − terminated) · (1/N) Σ_d Q⁻_d(s', argmax_a Q_d(s', a))`,
//!   where a transition spans `h` steps: 1 in the paper; with n-step
//!   returns (Sutton and Barto §7.1; Hessel et al., "Rainbow", AAAI 2018)
//!   `r` is the discounted sum of `h ≤ n` rewards.
//!   The end of a run period is a truncation: `terminated` stays 0 and the
//!   target bootstraps.
//! - **Loss.** The mean over branches of the importance-weighted squared TD
//!   error; priorities are the summed absolute TD errors over branches.
//!   Adam (lr 1e-4, β 0.9/0.999), gradients clipped to a global norm of 10,
//!   the target network copied every 1000 learning steps.
//! - **Exploration.** Per branch, a Gaussian around the greedy action on the
//!   normalised action scale (σ = 0.2 in training, 0 in evaluation); the
//!   DDQN baseline uses ε-greedy instead, which BDQ may use too, each branch
//!   on its own and at its own share of ε (`epsilon_scale`).
//!
//! The dueling double DQN baseline (one output per joint action) is this
//! network with a single branch.

mod actor;
mod hyperparameters;
mod learner;
mod network;
mod optimiser;
mod seed;
#[cfg(test)]
mod tests;

pub use crate::transitions::Transition;
pub use actor::{best_per_branch, Actor};
pub use hyperparameters::{Exploration, Hyperparameters};
pub use learner::{Agent, LearnStats};
pub use network::{averaged_double_q_target, dueling, independent_double_q_targets, Branches, Network};
pub use optimiser::flush_subnormals_to_zero;
