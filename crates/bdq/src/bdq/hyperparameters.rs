//! Every hyperparameter of the agents, in one documented struct, and how
//! they explore.

use serde::{Deserialize, Serialize};

/// Every hyperparameter of the agent, with the paper's values as defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Hyperparameters {
    /// Units of the shared trunk's two hidden layers.
    pub trunk: [i64; 2],
    /// Units of the hidden layer of the value head and of each branch.
    pub branch_hidden: i64,
    /// Adam's learning rate and moment decays.
    pub learning_rate: f64,
    pub adam_betas: [f64; 2],
    pub batch_size: usize,
    /// Discount per 15-minute step.
    pub gamma: f64,
    /// Learner steps between copies of the online network into the target.
    pub target_update_every: u64,
    /// Gradients are clipped to this global L2 norm (the paper leaves it
    /// open; 10 is Tavakoli et al.'s choice).
    pub grad_clip_norm: f64,
    pub buffer_capacity: usize,
    /// Prioritized replay: α, and β annealed from 0.4 to 1 over 2·10⁶ steps.
    pub priority_alpha: f64,
    pub priority_beta_start: f64,
    pub priority_beta_steps: u64,
    /// Transitions gathered before learning starts.
    pub learning_starts: usize,
    /// Steps per transition's return (n-step targets); 1 is the paper's.
    pub n_step: usize,
    /// Each branch bootstraps from its own next-state value instead of the
    /// branches' mean (Tavakoli et al.'s "independent" targets; the mean is
    /// theirs and the paper's), so that one branch's errors stay out of
    /// the others' targets.
    pub independent_targets: bool,
    /// Learning steps per environment step (the replay ratio), counted from
    /// `learning_starts` on: 1 is the paper's, 0.25 learns every fourth
    /// step, 2 twice a step. Chosen by learning curves (see the office's
    /// results README), not by assumption.
    pub updates_per_step: f64,
    /// Gaussian exploration σ on the normalised action scale (BDQ).
    pub exploration_sigma: f64,
    /// σ after `exploration_sigma_steps` environment steps, annealed
    /// linearly from `exploration_sigma`; None keeps σ constant (the
    /// paper's). A constant σ keeps every branch perturbed at every step,
    /// so the returns the values learn are those of a noisy policy and one
    /// branch's effect drowns in the others' noise.
    pub exploration_sigma_end: Option<f64>,
    pub exploration_sigma_steps: u64,
    /// How the agent explores; None is its kind's (BDQ Gaussian, DDQN
    /// ε-greedy). In TOML: "gaussian" or "epsilon-greedy".
    pub exploration: Option<Exploration>,
    /// ε-greedy from `epsilon_start` to `epsilon_end` over `epsilon_steps`.
    pub epsilon_start: f64,
    pub epsilon_end: f64,
    pub epsilon_steps: u64,
    /// ε-greedy only: one multiplier of ε per branch, in branch order
    /// (hvac, lighting, blind, window for BDQ); None is 1 for every
    /// branch. With `[1, 0.25, 0.25, 0.25]` the setpoint explores at
    /// DDQN-HVAC's rate while the other three add little to a step's
    /// chance of exploring somewhere.
    pub epsilon_scale: Option<Vec<f64>>,
    /// Branches (by index) that get a trunk of their own, of the shared
    /// trunk's sizes, instead of the shared one; the value head stays on
    /// the shared trunk. Empty is Tavakoli et al.'s and the paper's BDQ. With
    /// `[0]` the setpoint's advantages are learnt on features that the
    /// lights', blind's and window's gradients do not also shape, as
    /// DDQN-HVAC's are.
    pub own_trunks: Vec<usize>,
    pub seed: u64,
}

impl Default for Hyperparameters {
    fn default() -> Hyperparameters {
        Hyperparameters {
            trunk: [512, 256],
            branch_hidden: 128,
            learning_rate: 1e-4,
            adam_betas: [0.9, 0.999],
            batch_size: 64,
            gamma: 0.99,
            target_update_every: 1000,
            grad_clip_norm: 10.0,
            buffer_capacity: 1_000_000,
            priority_alpha: 0.6,
            priority_beta_start: 0.4,
            priority_beta_steps: 2_000_000,
            learning_starts: 1000,
            n_step: 1,
            independent_targets: false,
            updates_per_step: 1.0,
            exploration_sigma: 0.2,
            exploration_sigma_end: None,
            exploration_sigma_steps: 100_000,
            exploration: None,
            epsilon_start: 1.0,
            epsilon_end: 0.05,
            epsilon_steps: 50_000,
            epsilon_scale: None,
            own_trunks: Vec::new(),
            seed: 0,
        }
    }
}

/// How the agent explores while training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Exploration {
    /// BDQ: a Gaussian around the greedy action in each branch.
    #[serde(alias = "gaussian")]
    Gaussian,
    /// DDQN: a uniformly random action with probability ε, in each branch
    /// on its own. With one branch this is plain ε-greedy; with several, a
    /// step explores one subsystem while the others act greedily, so each
    /// branch's effect stands out of the others' noise.
    #[serde(alias = "epsilon-greedy")]
    EpsilonGreedy,
}
