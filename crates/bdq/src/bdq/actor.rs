//! Action selection: greedy, Gaussian or ε-greedy per branch, on the
//! learner's online network or on an [`Actor`]'s copy of it.

use rand::Rng;
use rand_distr::StandardNormal;
use tch::nn;
use tch::Tensor;

use super::hyperparameters::{Exploration, Hyperparameters};
use super::learner::Agent;
use super::network::Network;
use super::optimiser::flush_subnormals_to_zero;

/// Action selection on some network: the online one, or an [`Actor`]'s copy.
pub(super) struct Chooser<'a> {
    pub(super) network: &'a Network,
    pub(super) branch_sizes: &'a [i64],
    pub(super) state_size: i64,
    pub(super) hp: &'a Hyperparameters,
    pub(super) exploration: Exploration,
    /// Steps taken so far, which set the exploration schedule's point.
    pub(super) env_steps: u64,
}

impl Chooser<'_> {
    pub(super) fn greedy(&self, state: &[f32]) -> Vec<usize> {
        best_per_branch(&self.advantages(state), self.branch_sizes)
    }

    pub(super) fn advantages(&self, state: &[f32]) -> Vec<f32> {
        flush_subnormals_to_zero();
        let states = Tensor::from_slice(state).view([1, self.state_size]);
        let advantages = tch::no_grad(|| self.network.advantages(&states));
        Vec::<f32>::try_from(advantages.squeeze_dim(0)).expect("a float vector")
    }

    pub(super) fn epsilon(&self) -> f64 {
        let progress = (self.env_steps as f64 / self.hp.epsilon_steps.max(1) as f64).min(1.0);
        self.hp.epsilon_start + (self.hp.epsilon_end - self.hp.epsilon_start) * progress
    }

    pub(super) fn sigma(&self) -> f64 {
        let start = self.hp.exploration_sigma;
        let Some(end) = self.hp.exploration_sigma_end else { return start };
        let progress = (self.env_steps as f64 / self.hp.exploration_sigma_steps.max(1) as f64).min(1.0);
        start + (end - start) * progress
    }

    pub(super) fn explore<R: Rng + ?Sized>(&self, state: &[f32], rng: &mut R) -> Vec<usize> {
        self.perturb(&self.greedy(state), rng)
    }

    pub(super) fn perturb<R: Rng + ?Sized>(&self, greedy: &[usize], rng: &mut R) -> Vec<usize> {
        match self.exploration {
            Exploration::Gaussian => {
                let sigma = self.sigma();
                greedy
                    .iter()
                    .zip(self.branch_sizes)
                    .map(|(&index, &n)| {
                        if n == 1 {
                            return 0;
                        }
                        let scale = (n - 1) as f64;
                        let noise: f64 = rng.sample::<f64, _>(StandardNormal) * sigma;
                        ((index as f64 / scale + noise).clamp(0.0, 1.0) * scale).round() as usize
                    })
                    .collect()
            }
            Exploration::EpsilonGreedy => {
                let epsilon = self.epsilon();
                let scale = |d: usize| self.hp.epsilon_scale.as_ref().map_or(1.0, |scale| scale[d]);
                greedy
                    .iter()
                    .zip(self.branch_sizes)
                    .enumerate()
                    .map(
                        |(d, (&index, &n))| {
                            if rng.random::<f64>() < epsilon * scale(d) {
                                rng.random_range(0..n as usize)
                            } else {
                                index
                            }
                        },
                    )
                    .collect()
            }
        }
    }
}

/// The index of each branch's largest value in `flat`, the branches' values
/// side by side; ties go to the lowest index.
pub fn best_per_branch(flat: &[f32], branch_sizes: &[i64]) -> Vec<usize> {
    let mut start = 0;
    branch_sizes
        .iter()
        .map(|&n| {
            let branch = &flat[start..start + n as usize];
            start += n as usize;
            branch.iter().enumerate().fold(0, |best, (i, &v)| if v > branch[best] { i } else { best })
        })
        .collect()
}

/// A copy of an agent's online network that chooses the actions while the
/// agent learns on another thread (the learner beside EnergyPlus, Horgan et
/// al.'s actor/learner split, "Distributed Prioritized Experience Replay",
/// ICLR 2018, with one actor in lockstep): it acts as the agent would have
/// when it last caught up, and counts the steps it takes since, so that the
/// exploration schedule moves on as it does in the agent.
pub struct Actor {
    pub(super) store: nn::VarStore,
    pub(super) network: Network,
    pub(super) hp: Hyperparameters,
    pub(super) exploration: Exploration,
    pub(super) branch_sizes: Vec<i64>,
    pub(super) state_size: i64,
    pub(super) env_steps: u64,
}

impl std::fmt::Debug for Actor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Actor").field("env_steps", &self.env_steps).finish_non_exhaustive()
    }
}

impl Actor {
    /// An actor acting as `agent` does now.
    pub fn of(agent: &Agent) -> Actor {
        let mut store = nn::VarStore::new(agent.device);
        let network = Network::new(&store.root(), agent.state_size, &agent.branch_sizes, &agent.hp);
        store.copy(&agent.online_store).expect("the actor's network has the agent's layout");
        store.freeze();
        Actor {
            store,
            network,
            hp: agent.hp.clone(),
            exploration: agent.exploration,
            branch_sizes: agent.branch_sizes.clone(),
            state_size: agent.state_size,
            env_steps: agent.env_steps,
        }
    }

    /// Takes the agent's online weights and step count as they are now.
    pub fn catch_up(&mut self, agent: &Agent) {
        self.store.copy(&agent.online_store).expect("the actor's network has the agent's layout");
        self.env_steps = agent.env_steps;
    }

    /// Counts one step taken, for the exploration schedule.
    pub fn count_step(&mut self) {
        self.env_steps += 1;
    }

    fn chooser(&self) -> Chooser<'_> {
        Chooser {
            network: &self.network,
            branch_sizes: &self.branch_sizes,
            state_size: self.state_size,
            hp: &self.hp,
            exploration: self.exploration,
            env_steps: self.env_steps,
        }
    }

    pub fn greedy(&self, state: &[f32]) -> Vec<usize> {
        self.chooser().greedy(state)
    }

    pub fn explore<R: Rng + ?Sized>(&self, state: &[f32], rng: &mut R) -> Vec<usize> {
        self.chooser().explore(state, rng)
    }

    pub fn advantages(&self, state: &[f32]) -> Vec<f32> {
        self.chooser().advantages(state)
    }

    pub fn explore_around<R: Rng + ?Sized>(&self, greedy: &[usize], rng: &mut R) -> Vec<usize> {
        self.chooser().perturb(greedy, rng)
    }

    pub fn branch_sizes(&self) -> &[i64] {
        &self.branch_sizes
    }
}

/// Action selection on the learner's own online network, as it is now.
impl Agent {
    /// What chooses this agent's actions: its online network as it is now.
    fn chooser(&self) -> Chooser<'_> {
        Chooser {
            network: &self.online,
            branch_sizes: &self.branch_sizes,
            state_size: self.state_size,
            hp: &self.hp,
            exploration: self.exploration,
            env_steps: self.env_steps,
        }
    }

    /// The greedy action index of each branch, without gradients.
    pub fn greedy(&self, state: &[f32]) -> Vec<usize> {
        self.chooser().greedy(state)
    }

    /// Each branch's advantages for one state, side by side (`Σ n_d`
    /// values). Within a branch they differ from its Q-values by one
    /// constant, so several agents' sums rank actions as their mean
    /// Q-values do.
    pub fn advantages(&self, state: &[f32]) -> Vec<f32> {
        self.chooser().advantages(state)
    }

    /// ε of the DDQN baseline after `env_steps` steps.
    pub fn epsilon(&self) -> f64 {
        self.chooser().epsilon()
    }

    /// BDQ's Gaussian σ after `env_steps` steps.
    pub fn sigma(&self) -> f64 {
        self.chooser().sigma()
    }

    /// The training-time action: the greedy one, perturbed.
    pub fn explore<R: Rng + ?Sized>(&self, state: &[f32], rng: &mut R) -> Vec<usize> {
        self.chooser().explore(state, rng)
    }

    /// [`Agent::explore`] from the greedy indices already found (from
    /// [`Agent::advantages`], looked at first): the same draws, the same
    /// actions.
    pub fn explore_around<R: Rng + ?Sized>(&self, greedy: &[usize], rng: &mut R) -> Vec<usize> {
        self.chooser().perturb(greedy, rng)
    }
}
