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

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

use octopus_replay::{BetaSchedule, PrioritizedReplay};

use crate::transitions::TransitionSlots;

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

/// `Q_d = V + A_d − mean(A_d)`: the dueling aggregation of one branch.
pub fn dueling(value: &Tensor, advantages: &Tensor) -> Tensor {
    value + advantages - advantages.mean_dim(1, true, Kind::Float)
}

/// The branches side by side: every branch's columns in one `[batch, Σ n_d]`
/// tensor, and the constants that compute per branch on it in one
/// operation each. A learning step's cost is mostly libtorch's per
/// operation, so a loop over the branches of small operations costs more
/// than their arithmetic; these give the same numbers (up to the order of
/// summation) in a few operations whatever the number of branches.
#[derive(Debug)]
pub struct Branches {
    sizes: Vec<i64>,
    /// `[Σn, Σn]`, 1 where two columns are of one branch: `A · same` has
    /// each branch's sum of advantages in every one of its columns.
    same: Tensor,
    /// `[Σn]`: each column's branch size.
    counts: Tensor,
    /// `[D]`: each branch's first column.
    offsets: Tensor,
    /// `[D · n_max]`: each branch's columns, padded to the widest branch
    /// with the index of a column of −∞ appended after the last.
    padded: Tensor,
    widest: i64,
}

impl Branches {
    pub fn new(sizes: &[i64]) -> Branches {
        let total: i64 = sizes.iter().sum();
        let widest = sizes.iter().copied().max().unwrap_or(0);
        let (mut same, mut counts) = (vec![0f32; (total * total) as usize], Vec::new());
        let (mut offsets, mut padded) = (Vec::new(), Vec::new());
        let mut start = 0;
        for &n in sizes {
            offsets.push(start);
            for i in start..start + n {
                counts.push(n as f32);
                for j in start..start + n {
                    same[(i * total + j) as usize] = 1.0;
                }
            }
            padded.extend((0..widest).map(|k| if k < n { start + k } else { total }));
            start += n;
        }
        Branches {
            sizes: sizes.to_vec(),
            same: Tensor::from_slice(&same).view([total, total]),
            counts: Tensor::from_slice(&counts),
            offsets: Tensor::from_slice(&offsets),
            padded: Tensor::from_slice(&padded),
            widest,
        }
    }

    /// The first column of each branch.
    pub fn offsets(&self) -> Vec<i64> {
        Vec::<i64>::try_from(&self.offsets).expect("an integer vector")
    }

    /// [`dueling`] for every branch at once: `V` is `[batch, 1]`, `A` and
    /// the result `[batch, Σ n_d]`.
    pub fn dueling(&self, value: &Tensor, advantages: &Tensor) -> Tensor {
        value + advantages - advantages.matmul(&self.same) / &self.counts
    }

    /// `Q⁻_d(s', argmax_a Q_d(s', a))` for each branch, `[batch, D]`; ties
    /// go to the lowest action, as `argmax` gives them.
    pub fn double_q(&self, online_next: &Tensor, target_next: &Tensor) -> Tensor {
        let rows = online_next.size()[0];
        let below_all = Tensor::full([rows, 1], f64::NEG_INFINITY, (Kind::Float, online_next.device()));
        let per_branch = Tensor::cat(&[online_next, &below_all], 1).index_select(1, &self.padded).view([
            rows,
            self.sizes.len() as i64,
            self.widest,
        ]);
        let best = per_branch.argmax(2, false) + &self.offsets;
        target_next.gather(1, &best, false)
    }

    /// Each branch's own columns, `[batch, n_d]` each.
    pub fn split(&self, flat: &Tensor) -> Vec<Tensor> {
        flat.split_with_sizes(&self.sizes, 1)
    }
}

/// The averaged double-Q target, for every branch alike:
/// `y = r + γ^h (1 − terminated) (1/N) Σ_d Q⁻_d(s', argmax_a Q_d(s', a))`,
/// `h` being each transition's span in steps (`horizons`); `double_q` is
/// [`Branches::double_q`]'s `[batch, D]`.
pub fn averaged_double_q_target(
    rewards: &Tensor,
    terminated: &Tensor,
    gamma: f64,
    horizons: &Tensor,
    double_q: &Tensor,
) -> Tensor {
    let mean = double_q.mean_dim(1, false, Kind::Float);
    let discounts = Tensor::from(gamma).pow(horizons);
    rewards + discounts * (1.0 - terminated) * mean
}

/// The independent double-Q targets, one per branch, `[batch, D]`:
/// `y_d = r + γ^h (1 − terminated) Q⁻_d(s', argmax_a Q_d(s', a))`.
pub fn independent_double_q_targets(
    rewards: &Tensor,
    terminated: &Tensor,
    gamma: f64,
    horizons: &Tensor,
    double_q: &Tensor,
) -> Tensor {
    let discounts: Tensor = Tensor::from(gamma).pow(horizons) * (1.0 - terminated);
    rewards.unsqueeze(1) + discounts.unsqueeze(1) * double_q
}

/// Xavier (Glorot) uniform weights and zero biases.
fn layer(path: nn::Path<'_>, inputs: i64, outputs: i64) -> nn::Linear {
    let bound = (6.0 / (inputs + outputs) as f64).sqrt();
    let config = nn::LinearConfig {
        ws_init: nn::Init::Uniform { lo: -bound, up: bound },
        bs_init: Some(nn::Init::Const(0.0)),
        bias: true,
    };
    nn::linear(path, inputs, outputs, config)
}

/// The branching dueling network.
#[derive(Debug)]
pub struct Network {
    trunk: nn::Sequential,
    /// Per branch, the trunk of its own that `own_trunks` gives it.
    own_trunks: Vec<Option<nn::Sequential>>,
    value: nn::Sequential,
    branches: Vec<nn::Sequential>,
    pub layout: Branches,
}

impl Network {
    pub fn new(path: &nn::Path<'_>, state_size: i64, branch_sizes: &[i64], hp: &Hyperparameters) -> Network {
        let [first, second] = hp.trunk;
        let trunk_named = |prefix: &str| {
            nn::seq()
                .add(layer(path / format!("{prefix}trunk1"), state_size, first))
                .add_fn(|x| x.relu())
                .add(layer(path / format!("{prefix}trunk2"), first, second))
                .add_fn(|x| x.relu())
        };
        let trunk = trunk_named("");
        let own_trunks = (0..branch_sizes.len())
            .map(|d| hp.own_trunks.contains(&d).then(|| trunk_named(&format!("branch{d}_"))))
            .collect();
        let head = |name: String, outputs: i64| {
            nn::seq()
                .add(layer(path / format!("{name}_hidden"), second, hp.branch_hidden))
                .add_fn(|x| x.relu())
                .add(layer(path / format!("{name}_out"), hp.branch_hidden, outputs))
        };
        let value = head("value".into(), 1);
        let branches = branch_sizes.iter().enumerate().map(|(d, &n)| head(format!("branch{d}"), n)).collect();
        Network { trunk, own_trunks, value, branches, layout: Branches::new(branch_sizes) }
    }

    /// Each branch's input features: its own trunk's, else the shared ones.
    fn branch_outputs(&self, states: &Tensor, shared: &Tensor) -> Vec<Tensor> {
        self.branches
            .iter()
            .zip(&self.own_trunks)
            .map(|(branch, own)| match own {
                Some(trunk) => branch.forward(&trunk.forward(states)),
                None => branch.forward(shared),
            })
            .collect()
    }

    /// Each branch's advantages, side by side in one `[batch, Σ n_d]` tensor.
    /// The greedy action of a branch maximises its advantage as well as its
    /// Q-value (V and the mean are the same for all its actions), so the
    /// greedy path skips the value head.
    pub fn advantages(&self, states: &Tensor) -> Tensor {
        let shared = self.trunk.forward(states);
        Tensor::cat(&self.branch_outputs(states, &shared), 1)
    }

    /// Every branch's Q-values side by side, `[batch, Σ n_d]`.
    pub fn forward(&self, states: &Tensor) -> Tensor {
        let shared = self.trunk.forward(states);
        let value = self.value.forward(&shared);
        self.layout.dueling(&value, &Tensor::cat(&self.branch_outputs(states, &shared), 1))
    }
}

/// Adam (Kingma and Ba, ICLR 2015), written out because tch's optimiser
/// keeps its moment estimates out of reach, and a checkpoint must carry
/// them: `m ← β1 m + (1 − β1) g`, `v ← β2 v + (1 − β2) g²`,
/// `θ ← θ − lr · m̂ / (√v̂ + ε)` with the bias corrections `m̂ = m / (1 − β1^t)`,
/// `v̂ = v / (1 − β2^t)`. Gradients are first clipped together to a global
/// L2 norm.
///
/// All weights live in one flat tensor whose slices are the network's
/// variables, and each moment likewise: a step is a dozen tensor
/// operations however many layers there are. Variable by variable it was
/// about three hundred for this network, and libtorch's cost per
/// operation, not the arithmetic, was most of a learning step's time.
struct Adam {
    /// `m_<name>` and `v_<name>` for every trainable variable, so that
    /// checkpoints name them per variable; slices of `m` and `v`.
    moments: nn::VarStore,
    steps: i64,
    /// The online variables' names, in the order of their slices.
    names: Vec<String>,
    weights: Flat,
    m: Flat,
    v: Flat,
}

/// Tensors that are slices of one flat tensor, in order.
struct Flat {
    flat: Tensor,
    slices: Vec<Tensor>,
}

impl Flat {
    /// Makes `tensors` slices of one new flat tensor, keeping their values.
    fn new(tensors: Vec<Tensor>, device: Device) -> Flat {
        let total: i64 = tensors.iter().map(|t| t.numel() as i64).sum();
        let mut flat = Flat { flat: Tensor::zeros([total], (Kind::Float, device)), slices: tensors };
        flat.bind();
        flat
    }

    fn bind(&mut self) {
        let mut offset = 0;
        tch::no_grad(|| {
            for tensor in &mut self.slices {
                let size = tensor.size();
                let count = tensor.numel() as i64;
                let mut slice = self.flat.narrow(0, offset, count);
                slice.copy_(&tensor.detach().reshape([count]));
                tensor.set_data(&slice.view(size.as_slice()));
                offset += count;
            }
        });
    }

    /// Whether every tensor is still its slice. tch's loads (checkpoints,
    /// warm starts) copy into variables in place, so they stay slices;
    /// this is checked rather than assumed, because a weight that left the
    /// flat storage would silently stop learning.
    fn bound(&self) -> bool {
        let base = self.flat.data_ptr() as usize;
        let mut offset = 0;
        self.slices.iter().all(|tensor| {
            let bound = tensor.data_ptr() as usize == base + offset * std::mem::size_of::<f32>();
            offset += tensor.numel();
            bound
        })
    }

    /// Binds the slices again if anything replaced their storage.
    fn rebind_if_needed(&mut self) {
        if !self.bound() {
            self.bind();
        }
    }
}

const ADAM_EPSILON: f64 = 1e-8;

impl Adam {
    fn new(parameters: &nn::VarStore, device: Device) -> Adam {
        let mut variables: Vec<(String, Tensor)> = parameters.variables().into_iter().collect();
        variables.sort_by(|a, b| a.0.cmp(&b.0));
        let moments = nn::VarStore::new(device);
        let slots = |prefix: &str| -> Vec<Tensor> {
            variables
                .iter()
                .map(|(name, t)| {
                    moments.root().zeros_no_train(&format!("{prefix}_{}", name.replace('.', "_")), &t.size())
                })
                .collect()
        };
        let (m, v) = (Flat::new(slots("m"), device), Flat::new(slots("v"), device));
        let names = variables.iter().map(|(name, _)| name.clone()).collect();
        let weights = Flat::new(variables.into_iter().map(|(_, t)| t).collect(), device);
        Adam { moments, steps: 0, names, weights, m, v }
    }

    /// Zeroes the moments of the named variables: with no gradient their
    /// step is then exactly zero (frozen variables stay as they are).
    fn forget(&mut self, names: &[String]) {
        self.m.rebind_if_needed();
        self.v.rebind_if_needed();
        tch::no_grad(|| {
            for (i, _) in self.names.iter().enumerate().filter(|(_, name)| names.contains(name)) {
                let _ = self.m.slices[i].zero_();
                let _ = self.v.slices[i].zero_();
            }
        });
    }

    /// One step down the gradient of `loss`, clipped to the global L2 norm
    /// `hp.grad_clip_norm` first. The gradients come straight from
    /// autograd rather than through each variable's `.grad`, so there is
    /// nothing to zero between steps.
    fn step(&mut self, loss: &Tensor, hp: &Hyperparameters) {
        for flat in [&mut self.weights, &mut self.m, &mut self.v] {
            flat.rebind_if_needed();
        }
        self.steps += 1;
        let [beta1, beta2] = hp.adam_betas;
        let correction1 = 1.0 - beta1.powi(self.steps as i32);
        let correction2 = 1.0 - beta2.powi(self.steps as i32);
        let learning: Vec<&Tensor> = self.weights.slices.iter().filter(|w| w.requires_grad()).collect();
        let mut learnt = Tensor::run_backward(&[loss], &learning, false, false).into_iter();
        tch::no_grad(|| {
            // A frozen variable has no gradient: zeros in its slice.
            let gradients: Vec<Tensor> = self
                .weights
                .slices
                .iter()
                .map(|variable| match variable.requires_grad() {
                    true => learnt.next().expect("one gradient per learning variable").reshape([-1]),
                    false => Tensor::zeros([variable.numel() as i64], (Kind::Float, variable.device())),
                })
                .collect();
            let mut gradient = Tensor::cat(&gradients, 0);
            let norm = gradient.norm().double_value(&[]);
            if norm > hp.grad_clip_norm {
                let _ = gradient.g_mul_scalar_(hp.grad_clip_norm / (norm + 1e-6));
            }
            let _ = self.m.flat.lerp_(&gradient, 1.0 - beta1);
            let _ = self.v.flat.g_mul_scalar_(beta2).addcmul_(&gradient, &(&gradient * (1.0 - beta2)));
            let denominator = (&self.v.flat / correction2).sqrt_().g_add_scalar_(ADAM_EPSILON);
            let _ = self.weights.flat.addcdiv_(&(&self.m.flat * (-hp.learning_rate / correction1)), &denominator);
        });
    }
}

/// One stored experience.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub state: Vec<f32>,
    pub actions: Vec<i64>,
    /// The discounted sum of the `horizon` rewards from `state` on.
    pub reward: f32,
    /// The state `horizon` steps after `state`.
    pub next_state: Vec<f32>,
    /// True only for a real end of the task; a run period's end is a truncation.
    pub terminated: bool,
    /// Steps from `state` to `next_state`: 1, or up to `n_step` (fewer at
    /// the end of a run period). Replay saved before n-step returns holds 1.
    #[serde(default = "one_step")]
    pub horizon: u32,
}

fn one_step() -> u32 {
    1
}

/// What one learning step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnStats {
    pub loss: f64,
    pub mean_abs_td: f64,
}

/// The learner: online and target networks, optimiser, replay, counters.
pub struct Agent {
    pub hp: Hyperparameters,
    pub exploration: Exploration,
    pub branch_sizes: Vec<i64>,
    pub state_size: i64,
    online_store: nn::VarStore,
    target_store: nn::VarStore,
    online: Network,
    target: Network,
    optimizer: Adam,
    pub replay: PrioritizedReplay<Transition, TransitionSlots>,
    /// Transitions observed and learning steps taken, over all episodes.
    pub env_steps: u64,
    pub learn_steps: u64,
    /// Environment and learning steps when this process's replay first
    /// held enough to learn: the replay ratio counts from here, so a run
    /// resumed without its replay does not owe the updates it could not
    /// take while the buffer refilled.
    pace_from: Option<(u64, u64)>,
    /// Transitions stored since the last [`Agent::learn_owed`].
    unlearnt: u64,
    /// Online weights kept fixed (`freeze`): learning updates the others.
    frozen: Vec<String>,
    device: Device,
}

impl std::fmt::Debug for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Agent")
            .field("branch_sizes", &self.branch_sizes)
            .field("state_size", &self.state_size)
            .field("env_steps", &self.env_steps)
            .field("learn_steps", &self.learn_steps)
            .finish_non_exhaustive()
    }
}

impl Agent {
    pub fn new(
        state_size: usize,
        branch_sizes: &[usize],
        exploration: Exploration,
        hp: Hyperparameters,
    ) -> Result<Agent, tch::TchError> {
        if let Some(scale) = &hp.epsilon_scale {
            if scale.len() != branch_sizes.len() || scale.iter().any(|s| !(0.0..=1.0).contains(s)) {
                return Err(tch::TchError::Kind(format!(
                    "epsilon_scale {scale:?} needs one multiplier from 0 to 1 for each of the {} branches",
                    branch_sizes.len()
                )));
            }
        }
        if let Some(&branch) = hp.own_trunks.iter().find(|&&d| d >= branch_sizes.len()) {
            return Err(tch::TchError::Kind(format!(
                "own_trunks names branch {branch}, but there are {} branches (numbered from 0)",
                branch_sizes.len()
            )));
        }
        let device = Device::Cpu;
        tch::manual_seed(hp.seed as i64);
        let branch_sizes: Vec<i64> = branch_sizes.iter().map(|&n| n as i64).collect();
        let state_size = state_size as i64;
        let online_store = nn::VarStore::new(device);
        let online = Network::new(&online_store.root(), state_size, &branch_sizes, &hp);
        let mut target_store = nn::VarStore::new(device);
        let target = Network::new(&target_store.root(), state_size, &branch_sizes, &hp);
        target_store.copy(&online_store)?;
        target_store.freeze();
        let optimizer = Adam::new(&online_store, device);
        let slots = TransitionSlots::new(state_size as usize, branch_sizes.len());
        let replay = PrioritizedReplay::with_slots(slots, hp.buffer_capacity, hp.priority_alpha);
        Ok(Agent {
            hp,
            exploration,
            branch_sizes,
            state_size,
            online_store,
            target_store,
            online,
            target,
            optimizer,
            replay,
            env_steps: 0,
            learn_steps: 0,
            pace_from: None,
            unlearnt: 0,
            frozen: Vec::new(),
            device,
        })
    }

    /// Keeps the named online weights fixed from now on: no gradient
    /// reaches them, so the optimiser leaves them as they are (a BDQ agent
    /// whose trunk, value head and HVAC branch came from a trained DDQN-HVAC
    /// agent then learns only its other branches). Unknown names are an
    /// error that names them.
    pub fn freeze(&mut self, names: &[String]) -> Result<(), tch::TchError> {
        let variables = self.online_store.variables();
        let unknown: Vec<&String> = names.iter().filter(|name| !variables.contains_key(*name)).collect();
        if !unknown.is_empty() {
            return Err(tch::TchError::Kind(format!("no online weights named {unknown:?} to freeze")));
        }
        for name in names {
            let _ = variables[name].set_requires_grad(false);
            if !self.frozen.contains(name) {
                self.frozen.push(name.clone());
            }
        }
        self.frozen.sort();
        self.optimizer.forget(names);
        Ok(())
    }

    /// The online weights kept fixed, by name.
    pub fn frozen(&self) -> &[String] {
        &self.frozen
    }

    fn states(&self, rows: &[&[f32]]) -> Tensor {
        let flat: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
        Tensor::from_slice(&flat).view([rows.len() as i64, self.state_size]).to(self.device)
    }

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

    /// Writes the online network's greedy path (state to each branch's
    /// advantages, side by side) as a TorchScript module, traced on one
    /// state, for Python without this crate (`octopus export`).
    pub fn export_greedy(&self, path: &std::path::Path) -> Result<(), tch::TchError> {
        // A copy whose weights need no gradient: a traced module keeps them
        // as its constants.
        let mut store = nn::VarStore::new(tch::Device::Cpu);
        let network = Network::new(&store.root(), self.state_size, &self.branch_sizes, &self.hp);
        store.copy(&self.online_store)?;
        store.freeze();
        let example = Tensor::zeros([1, self.state_size], (tch::Kind::Float, tch::Device::Cpu));
        let module = tch::no_grad(|| {
            tch::CModule::create_by_tracing("OctopusGreedy", "forward", &[example], &mut |inputs| {
                vec![network.advantages(&inputs[0])]
            })
        })?;
        module.save(path)
    }

    /// Greedy Q-values of each branch for one state (tests, diagnostics).
    pub fn q_values(&self, state: &[f32]) -> Vec<Vec<f32>> {
        tch::no_grad(|| {
            let q = self.online.forward(&self.states(&[state]));
            self.online
                .layout
                .split(&q)
                .iter()
                .map(|branch| Vec::<f32>::try_from(branch.squeeze_dim(0)).expect("a float vector"))
                .collect()
        })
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

    /// Stores a transition and, once enough are stored, takes the learning
    /// steps the replay ratio owes ([`Agent::learn_owed`]). Returns the last
    /// step's statistics and how many steps were taken, if any.
    pub fn observe(&mut self, transition: Transition) -> Option<(LearnStats, u64)> {
        self.store(transition);
        self.learn_owed()
    }

    /// Stores a transition without learning from it yet.
    pub fn store(&mut self, transition: Transition) {
        self.replay.push(transition);
        self.env_steps += 1;
        self.unlearnt += 1;
    }

    /// Takes the learning steps the replay ratio owes for the transitions
    /// stored so far: `updates_per_step` per environment step from the one
    /// that filled the buffer to `learning_starts` on. Returns the last
    /// step's statistics and how many steps were taken, if any.
    pub fn learn_owed(&mut self) -> Option<(LearnStats, u64)> {
        let starts = self.hp.learning_starts.max(self.hp.batch_size);
        if self.replay.len() < starts {
            return None;
        }
        // The step that filled the buffer may lie inside the batch stored
        // since the last call (the learner beside EnergyPlus stores a day at
        // a time); the pace counts from it as if each had been learnt from
        // on arrival. A buffer full before the batch (a resumed replay)
        // counts from the batch's first transition.
        let unlearnt = std::mem::take(&mut self.unlearnt);
        let filled_ago = ((self.replay.len() - starts) as u64).min(unlearnt.saturating_sub(1));
        let (env_from, learn_from) = *self.pace_from.get_or_insert((self.env_steps - filled_ago, self.learn_steps));
        let owed = learn_from + ((self.env_steps + 1 - env_from) as f64 * self.hp.updates_per_step).floor() as u64;
        let mut stats = None;
        let mut taken = 0;
        while self.learn_steps < owed {
            stats = Some(self.learn());
            taken += 1;
        }
        stats.map(|stats| (stats, taken))
    }

    /// One gradient step on a prioritized minibatch.
    pub fn learn(&mut self) -> LearnStats {
        // Per call, not once: the caller's thread may differ between calls
        // (an async runtime), and the register is per thread.
        flush_subnormals_to_zero();
        let beta = BetaSchedule { start: self.hp.priority_beta_start, end: 1.0, steps: self.hp.priority_beta_steps }
            .value(self.learn_steps);
        let mut rng = rand::rngs::StdRng::seed_from_u64_mix(self.hp.seed, self.learn_steps);
        let batch =
            self.replay.sample_positions(self.hp.batch_size, beta, &mut rng).expect("enough transitions were stored");
        let size = batch.indices.len() as i64;
        let slots = self.replay.slots();
        let rows = |row: fn(&TransitionSlots, usize) -> &[f32]| {
            self.states(&batch.indices.iter().map(|&i| row(slots, i)).collect::<Vec<_>>())
        };
        let (states, next_states) = (rows(TransitionSlots::state), rows(TransitionSlots::next_state));
        let column = |value: &dyn Fn(usize) -> f32| {
            Tensor::from_slice(&batch.indices.iter().map(|&i| value(i)).collect::<Vec<_>>()).to(self.device)
        };
        // Each branch's action as its column among all branches' side by side.
        let offsets = self.online.layout.offsets();
        let columns: Vec<i64> = batch
            .indices
            .iter()
            .flat_map(|&i| slots.actions(i).iter().zip(&offsets).map(|(&a, offset)| i64::from(a) + offset))
            .collect();
        let columns = Tensor::from_slice(&columns).view([size, self.branch_sizes.len() as i64]).to(self.device);
        let rewards = column(&|i| slots.reward(i));
        let terminated = column(&|i| f32::from(u8::from(slots.terminated(i))));
        let weights = Tensor::from_slice(&batch.weights.iter().map(|&w| w as f32).collect::<Vec<_>>()).to(self.device);
        let horizons = column(&|i| slots.horizon(i) as f32);

        // The online network's pass over s' only picks the double-Q argmax:
        // without gradients, apart from the pass over s. (One pass over
        // both, with s' detached, saves a dozen operations but has the
        // backward pass run over twice the rows.)
        let q = self.online.forward(&states);
        let targets = tch::no_grad(|| {
            let online_next = self.online.forward(&next_states);
            let target_next = self.target.forward(&next_states);
            let double_q = self.online.layout.double_q(&online_next, &target_next);
            if self.hp.independent_targets {
                independent_double_q_targets(&rewards, &terminated, self.hp.gamma, &horizons, &double_q)
            } else {
                averaged_double_q_target(&rewards, &terminated, self.hp.gamma, &horizons, &double_q).unsqueeze(1)
            }
        });

        // Each branch's TD error on its own action, `[batch, D]`; the loss is
        // the mean over branches of each branch's weighted mean square.
        let td = &targets - q.gather(1, &columns, false);
        let abs_td = td.abs().detach().sum_dim_intlist(1, false, Kind::Float);
        let loss = (weights.unsqueeze(1) * td.square()).mean(Kind::Float);
        self.optimizer.step(&loss, &self.hp);

        let priorities = Vec::<f64>::try_from(abs_td.to_kind(Kind::Double)).expect("a float vector");
        self.replay.update(&batch.indices, &priorities).expect("priorities of sampled positions are finite");
        self.learn_steps += 1;
        if self.learn_steps % self.hp.target_update_every == 0 {
            self.sync_target();
        }
        LearnStats {
            loss: loss.double_value(&[]),
            mean_abs_td: priorities.iter().sum::<f64>() / priorities.len() as f64,
        }
    }

    /// Copies the online network into the target network.
    pub fn sync_target(&mut self) {
        self.target_store.copy(&self.online_store).expect("both networks have the same layout");
    }

    pub fn online_store(&self) -> &nn::VarStore {
        &self.online_store
    }

    /// The online and target networks' variables and Adam's moments, for checkpoints.
    pub fn stores_mut(&mut self) -> (&mut nn::VarStore, &mut nn::VarStore, &mut nn::VarStore) {
        (&mut self.online_store, &mut self.target_store, &mut self.optimizer.moments)
    }

    /// Adam's step count (its bias correction), for checkpoints.
    pub fn optimizer_steps(&self) -> i64 {
        self.optimizer.steps
    }

    pub fn set_optimizer_steps(&mut self, steps: i64) {
        self.optimizer.steps = steps;
    }
}

/// Action selection on some network: the online one, or an [`Actor`]'s copy.
struct Chooser<'a> {
    network: &'a Network,
    branch_sizes: &'a [i64],
    state_size: i64,
    hp: &'a Hyperparameters,
    exploration: Exploration,
    /// Steps taken so far, which set the exploration schedule's point.
    env_steps: u64,
}

impl Chooser<'_> {
    fn greedy(&self, state: &[f32]) -> Vec<usize> {
        best_per_branch(&self.advantages(state), self.branch_sizes)
    }

    fn advantages(&self, state: &[f32]) -> Vec<f32> {
        flush_subnormals_to_zero();
        let states = Tensor::from_slice(state).view([1, self.state_size]);
        let advantages = tch::no_grad(|| self.network.advantages(&states));
        Vec::<f32>::try_from(advantages.squeeze_dim(0)).expect("a float vector")
    }

    fn epsilon(&self) -> f64 {
        let progress = (self.env_steps as f64 / self.hp.epsilon_steps.max(1) as f64).min(1.0);
        self.hp.epsilon_start + (self.hp.epsilon_end - self.hp.epsilon_start) * progress
    }

    fn sigma(&self) -> f64 {
        let start = self.hp.exploration_sigma;
        let Some(end) = self.hp.exploration_sigma_end else { return start };
        let progress = (self.env_steps as f64 / self.hp.exploration_sigma_steps.max(1) as f64).min(1.0);
        start + (end - start) * progress
    }

    fn explore<R: Rng + ?Sized>(&self, state: &[f32], rng: &mut R) -> Vec<usize> {
        self.perturb(&self.greedy(state), rng)
    }

    fn perturb<R: Rng + ?Sized>(&self, greedy: &[usize], rng: &mut R) -> Vec<usize> {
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
    store: nn::VarStore,
    network: Network,
    hp: Hyperparameters,
    exploration: Exploration,
    branch_sizes: Vec<i64>,
    state_size: i64,
    env_steps: u64,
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

/// Sets the calling thread's SSE control register to flush subnormal
/// floats to zero (FTZ) and read them as zero (DAZ), as PyTorch's
/// `set_flush_denormal(True)` does; tch does not expose that call.
///
/// Why: Adam's second moment of a weight whose gradient stays 0 (a dead
/// ReLU) decays by β2 every step until it is subnormal, and x86 cores take
/// many times longer on subnormal operands. Measured on the paper's network
/// without this: 2976 updates took 29 s in the second January episode and
/// 103 s in the fifth, and `perf` put libtorch's element-wise mul, div and
/// add kernels (Adam's) at 39 % of samples against 15 % for the matrix
/// products; with it, the matrix products lead and the element-wise kernels
/// are under 10 %. The values lost are below 1.2e-38, far under anything
/// that moves a weight.
/// Threads libtorch starts later inherit the setting (POSIX threads take
/// their creator's floating-point environment).
///
/// `OCTOPUS_KEEP_SUBNORMALS=1` leaves the register alone, to measure the
/// difference (`cargo run --release --example learner_cost`).
pub fn flush_subnormals_to_zero() {
    static KEEP: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if *KEEP.get_or_init(|| std::env::var_os("OCTOPUS_KEEP_SUBNORMALS").is_some_and(|v| v == "1")) {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    #[allow(deprecated)] // _mm_setcsr: std has no other way to set FTZ/DAZ
    unsafe {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        const FLUSH_TO_ZERO: u32 = 1 << 15;
        const DENORMALS_ARE_ZERO: u32 = 1 << 6;
        _mm_setcsr(_mm_getcsr() | FLUSH_TO_ZERO | DENORMALS_ARE_ZERO);
    }
}

/// A seeded generator per (seed, counter), so that runs and resumed runs draw alike.
trait SeedMix {
    fn seed_from_u64_mix(seed: u64, counter: u64) -> Self;
}

impl SeedMix for rand::rngs::StdRng {
    fn seed_from_u64_mix(seed: u64, counter: u64) -> Self {
        use rand::SeedableRng;
        rand::rngs::StdRng::seed_from_u64(seed ^ counter.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use rand::SeedableRng;

    fn tensor(rows: &[&[f32]]) -> Tensor {
        let flat: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
        Tensor::from_slice(&flat).view([rows.len() as i64, rows[0].len() as i64])
    }

    fn values(t: &Tensor) -> Vec<f32> {
        Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()
    }

    #[test]
    fn dueling_aggregation_subtracts_the_mean_advantage() {
        // V = 2, A = (1, 2, 6): mean 3, so Q = 2 + A − 3 = (0, 1, 5).
        let q = dueling(&tensor(&[&[2.0], &[-1.0]]), &tensor(&[&[1.0, 2.0, 6.0], &[0.0, 0.0, 3.0]]));
        assert_eq!(values(&q), [0.0, 1.0, 5.0, -2.0, -2.0, 1.0]);
    }

    #[test]
    fn the_target_averages_double_q_values_over_branches_or_keeps_each_its_own() {
        // Two branches, one transition. The online network picks action 2
        // in branch 0 and action 0 in branch 1; the target network values
        // those at 4 and 1: y = 1 + 0.5 · (4 + 1) / 2 = 2.25.
        let branches = Branches::new(&[3, 2]);
        let online = tensor(&[&[0.0, 1.0, 9.0, 5.0, 3.0]]);
        let target = tensor(&[&[7.0, 7.0, 4.0, 1.0, 8.0]]);
        let double_q = branches.double_q(&online, &target);
        assert_eq!(values(&double_q), [4.0, 1.0]);
        let (reward, running) = (Tensor::from_slice(&[1.0f32]), Tensor::from_slice(&[0.0f32]));
        let span = |steps: f32| Tensor::from_slice(&[steps]);
        let y = averaged_double_q_target(&reward, &running, 0.5, &span(1.0), &double_q);
        assert_eq!(values(&y), [2.25]);
        // Spanning three steps, it discounts by 0.5³: y = 1 + 0.125 · 2.5.
        let y = averaged_double_q_target(&reward, &running, 0.5, &span(3.0), &double_q);
        assert_eq!(values(&y), [1.3125]);
        // Independent targets: each branch its own double-Q value,
        // y_0 = 1 + 0.5 · 4 = 3 and y_1 = 1 + 0.5 · 1 = 1.5.
        let ys = independent_double_q_targets(&reward, &running, 0.5, &span(1.0), &double_q);
        assert_eq!(values(&ys), [3.0, 1.5]);
    }

    #[test]
    fn branches_side_by_side_compute_as_each_on_its_own() {
        // Branches of 3, 1 and 2 actions.
        let branches = Branches::new(&[3, 1, 2]);
        let advantages = tensor(&[&[1.0, 2.0, 6.0, 4.0, -1.0, 3.0], &[0.0, 5.0, 5.0, 7.0, 2.0, 2.0]]);
        let value = tensor(&[&[2.0], &[-1.0]]);
        let each: Vec<Tensor> = branches.split(&advantages).iter().map(|a| dueling(&value, a)).collect();
        assert_eq!(values(&branches.dueling(&value, &advantages)), values(&Tensor::cat(&each, 1)));
        // The online values pick each branch's best action (ties to the
        // lowest: 5 and 5 in row 1, 2 and 2), the target values value it.
        let target = tensor(&[&[10.0, 11.0, 12.0, 13.0, 14.0, 15.0], &[10.0, 11.0, 12.0, 13.0, 14.0, 15.0]]);
        assert_eq!(values(&branches.double_q(&advantages, &target)), [12.0, 13.0, 15.0, 11.0, 13.0, 14.0]);
    }

    #[test]
    fn a_terminated_transition_does_not_bootstrap_and_a_truncated_one_does() {
        let branches = Branches::new(&[2]);
        let double_q = branches.double_q(&tensor(&[&[0.0, 1.0], &[0.0, 1.0]]), &tensor(&[&[3.0, 10.0], &[3.0, 10.0]]));
        let rewards = Tensor::from_slice(&[-1.0f32, -1.0]);
        // Row 0 terminated, row 1 truncated (the end of a run period).
        let ones = Tensor::from_slice(&[1.0f32, 1.0]);
        let y = averaged_double_q_target(&rewards, &Tensor::from_slice(&[1.0f32, 0.0]), 0.9, &ones, &double_q);
        assert_eq!(values(&y), [-1.0, -1.0 + 0.9 * 10.0]);
    }

    #[test]
    fn our_adam_steps_as_libtorchs_does() {
        use tch::nn::OptimizerConfig;
        let hp = Hyperparameters { learning_rate: 0.05, ..Hyperparameters::default() };
        let ours = nn::VarStore::new(Device::Cpu);
        let layer_a = layer(ours.root() / "l", 3, 2);
        let mut theirs = nn::VarStore::new(Device::Cpu);
        let layer_b = layer(theirs.root() / "l", 3, 2);
        theirs.copy(&ours).unwrap();
        let mut adam = Adam::new(&ours, Device::Cpu);
        let mut reference = nn::Adam { beta1: 0.9, beta2: 0.999, wd: 0.0, eps: ADAM_EPSILON, amsgrad: false }
            .build(&theirs, 0.05)
            .unwrap();
        let x = tensor(&[&[1.0, -2.0, 0.5], &[0.3, 0.1, -1.0]]);
        let y = tensor(&[&[1.0, 0.0], &[-1.0, 2.0]]);
        let mut step_both = |adam: &mut Adam| {
            adam.step(&(layer_a.forward(&x) - &y).square().mean(Kind::Float), &hp);
            reference.zero_grad();
            (layer_b.forward(&x) - &y).square().mean(Kind::Float).backward();
            reference.step();
        };
        let same = |ours: &nn::VarStore, theirs: &nn::VarStore, when: &str| {
            for (name, a) in ours.variables() {
                let b = &theirs.variables()[&name];
                assert!((a - b).abs().max().double_value(&[]) < 1e-6, "{name} differs {when}");
            }
        };
        for _ in 0..5 {
            step_both(&mut adam);
        }
        same(&ours, &theirs, "after five steps");
        // A weight whose storage was replaced (not copied into) is bound
        // to the flat weights again, values kept, and goes on learning.
        let mut weight = ours.variables()["l.weight"].shallow_clone();
        tch::no_grad(|| weight.set_data(&weight.copy()));
        assert!(!adam.weights.bound());
        for _ in 0..3 {
            step_both(&mut adam);
        }
        assert!(adam.weights.bound());
        same(&ours, &theirs, "after a weight's storage was replaced");
    }

    #[test]
    fn regression_subnormal_moments_are_flushed_to_zero() {
        // Guards the learner's slowdown over training: Adam's decaying
        // moments turned subnormal and each operation on them slow.
        flush_subnormals_to_zero();
        let tiny = Tensor::from_slice(&[1e-30f32, 1.0]);
        let product = values(&(&tiny * 1e-10));
        assert_eq!(product[0], 0.0, "1e-40 is subnormal and flushed");
        assert!((product[1] - 1e-10).abs() < 1e-16, "normal values are kept");
    }

    #[test]
    fn weights_are_xavier_uniform_and_biases_zero() {
        let hp = Hyperparameters { trunk: [32, 16], branch_hidden: 8, ..Hyperparameters::default() };
        let agent = Agent::new(10, &[5, 3], Exploration::Gaussian, hp).unwrap();
        let variables = agent.online_store().variables();
        let trunk = &variables["trunk1.weight"];
        let bound = (6.0_f64 / (10.0 + 32.0)).sqrt();
        assert!(trunk.abs().max().double_value(&[]) <= bound);
        assert!(trunk.abs().max().double_value(&[]) > bound * 0.5, "spread over the range");
        assert_eq!(variables["trunk1.bias"].abs().sum(Kind::Float).double_value(&[]), 0.0);
        assert_eq!(agent.q_values(&[0.5; 10]).iter().map(Vec::len).collect::<Vec<_>>(), [5, 3]);
    }

    /// A network small enough for tests that learn little or nothing.
    fn tiny() -> Hyperparameters {
        Hyperparameters { trunk: [8, 8], branch_hidden: 4, ..Hyperparameters::default() }
    }

    /// One learning step over a buffer that holds one transition (four
    /// times, so that a batch of four draws only it), with the TD errors
    /// worked out by hand from the networks before the step: a learner that
    /// read s' from the wrong slot, ignored the terminal flag or discounted
    /// by γ rather than γ^h gives other errors.
    #[test]
    fn learn_bootstraps_from_the_sampled_next_state_over_its_horizon_unless_terminal() {
        let (state, next_state) = ([0.1f32, 0.2, 0.3], [0.9f32, -0.4, 0.7]);
        let (actions, reward, gamma, horizon) = ([2i64, 1], 0.5f32, 0.9f64, 3u32);
        for terminated in [false, true] {
            let hp = Hyperparameters { batch_size: 4, gamma, learning_starts: 1_000, ..tiny() };
            let mut agent = Agent::new(3, &[5, 4], Exploration::Gaussian, hp).unwrap();
            agent.sync_target();
            for _ in 0..4 {
                agent.store(Transition {
                    state: state.to_vec(),
                    actions: actions.to_vec(),
                    reward,
                    next_state: next_state.to_vec(),
                    terminated,
                    horizon,
                });
            }
            // Online and target agree before the step: the double-Q value of
            // each branch is its largest Q-value at s'.
            let best_next: Vec<f64> = agent
                .q_values(&next_state)
                .iter()
                .map(|branch| branch.iter().copied().fold(f32::MIN, f32::max) as f64)
                .collect();
            let bootstrap = best_next.iter().sum::<f64>() / best_next.len() as f64;
            let target = reward as f64 + if terminated { 0.0 } else { gamma.powi(horizon as i32) * bootstrap };
            let q = agent.q_values(&state);
            let expected: f64 =
                actions.iter().zip(&q).map(|(&a, branch)| (target - branch[a as usize] as f64).abs()).sum();
            let stats = agent.learn();
            assert!(
                (stats.mean_abs_td - expected).abs() < 1e-5 * expected.max(1.0),
                "terminated {terminated}: Σ|TD| {} against {expected} by hand",
                stats.mean_abs_td
            );
        }
    }

    #[test]
    fn each_branch_picks_its_first_largest_value() {
        let cases: [(&[f32], &[i64], &[usize]); 4] = [
            (&[0.0, 2.0, 1.0], &[3], &[1]),
            (&[1.0, 1.0, 0.5, -1.0, -2.0], &[3, 2], &[0, 0]),
            (&[-3.0, -1.0, 4.0, 4.0], &[2, 2], &[1, 0]),
            (&[7.0], &[1], &[0]),
        ];
        for (flat, sizes, expected) in cases {
            assert_eq!(best_per_branch(flat, sizes), expected, "{flat:?} over {sizes:?}");
        }
    }

    #[test]
    fn summed_advantages_rank_actions_as_the_mean_q_value_does() {
        // What an ensemble's greedy step rests on: within a branch each
        // agent's Q-values and advantages differ by one constant.
        let agents: Vec<Agent> = (0..3)
            .map(|seed| Agent::new(2, &[5, 4], Exploration::EpsilonGreedy, Hyperparameters { seed, ..tiny() }).unwrap())
            .collect();
        for state in [[0.3_f32, -1.2], [2.0, 0.5], [-0.7, 0.1]] {
            let mut sum = vec![0.0; 9];
            let mut mean_q = [vec![0.0; 5], vec![0.0; 4]];
            for agent in &agents {
                sum.iter_mut().zip(agent.advantages(&state)).for_each(|(total, a)| *total += a);
                for (branch, q) in mean_q.iter_mut().zip(agent.q_values(&state)) {
                    branch.iter_mut().zip(q).for_each(|(total, q)| *total += q / 3.0);
                }
            }
            let by_q: Vec<usize> = mean_q.iter().map(|q| best_per_branch(q, &[q.len() as i64])[0]).collect();
            assert_eq!(best_per_branch(&sum, &[5, 4]), by_q, "state {state:?}");
        }
    }

    #[test]
    fn a_branch_with_its_own_trunk_does_not_read_the_shared_one() {
        let hp = Hyperparameters { own_trunks: vec![0], ..tiny() };
        let agent = Agent::new(2, &[3, 2], Exploration::EpsilonGreedy, hp).unwrap();
        let names: Vec<String> = agent.online_store().variables().into_keys().collect();
        for name in ["trunk1.weight", "branch0_trunk1.weight", "branch0_trunk2.bias"] {
            assert!(names.contains(&name.to_owned()), "{name} in {names:?}");
        }
        assert!(!names.iter().any(|n| n.starts_with("branch1_trunk")), "{names:?}");
        let state = tensor(&[&[0.4, -0.7]]);
        let before = values(&agent.online.advantages(&state));
        tch::no_grad(|| {
            let _ = agent.online_store().variables()["trunk2.weight"].shallow_clone().fill_(0.5);
        });
        let after = values(&agent.online.advantages(&state));
        assert_eq!(before[..3], after[..3], "branch 0's advantages come from its own trunk");
        assert_ne!(before[3..], after[3..], "branch 1's from the shared one");

        let misnamed = Hyperparameters { own_trunks: vec![2], ..tiny() };
        let error = Agent::new(2, &[3, 2], Exploration::EpsilonGreedy, misnamed).unwrap_err().to_string();
        assert!(error.contains("own_trunks names branch 2, but there are 2 branches"), "{error}");
    }

    #[test]
    fn frozen_weights_stay_as_they_are_while_the_others_learn() {
        let hp = Hyperparameters { batch_size: 4, learning_starts: 4, ..tiny() };
        let mut agent = Agent::new(2, &[3, 2], Exploration::EpsilonGreedy, hp).unwrap();
        let frozen: Vec<String> =
            ["trunk1.weight", "trunk1.bias", "trunk2.weight", "trunk2.bias", "branch0_out.weight"]
                .map(String::from)
                .to_vec();
        agent.freeze(&frozen).unwrap();
        assert!(agent.freeze(&["trunk3.weight".to_owned()]).is_err(), "an unknown name is refused");
        let weights = |agent: &Agent| -> BTreeMap<String, Vec<f32>> {
            agent
                .online_store()
                .variables()
                .into_iter()
                .map(|(name, t)| (name, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()))
                .collect()
        };
        let before = weights(&agent);
        for i in 0..12 {
            agent.observe(Transition {
                state: vec![i as f32 / 12.0, 0.5],
                actions: vec![i % 3, i % 2],
                reward: -(i as f32),
                next_state: vec![0.3, 0.2],
                terminated: false,
                horizon: 1,
            });
        }
        assert!(agent.learn_steps > 0);
        let after = weights(&agent);
        for (name, values) in &after {
            let same = values == &before[name];
            assert_eq!(same, frozen.contains(name), "{name}: frozen {}", frozen.contains(name));
        }
    }

    #[test]
    fn gaussian_sigma_anneals_only_when_an_end_is_given() {
        let hp = Hyperparameters { exploration_sigma: 0.2, ..tiny() };
        let constant = Agent::new(2, &[3], Exploration::Gaussian, hp.clone()).unwrap();
        let annealing = Hyperparameters { exploration_sigma_end: Some(0.04), exploration_sigma_steps: 1000, ..hp };
        let mut agent = Agent::new(2, &[3], Exploration::Gaussian, annealing).unwrap();
        assert_eq!(constant.sigma(), 0.2);
        // (environment steps, σ)
        for (steps, sigma) in [(0, 0.2), (500, 0.12), (1000, 0.04), (5000, 0.04)] {
            agent.env_steps = steps;
            assert!((agent.sigma() - sigma).abs() < 1e-12, "{steps} steps: σ {}", agent.sigma());
        }
    }

    /// The same one-step transition, over and over: for counting updates.
    fn transition() -> Transition {
        Transition {
            state: vec![0.5; 2],
            actions: vec![1],
            reward: -1.0,
            next_state: vec![0.5; 2],
            terminated: false,
            horizon: 1,
        }
    }

    /// A one-branch agent that learns from its 64th transition on, every second step.
    fn pacing_agent() -> Agent {
        let hp = Hyperparameters { batch_size: 8, learning_starts: 64, updates_per_step: 0.5, ..tiny() };
        Agent::new(2, &[3], Exploration::Gaussian, hp).unwrap()
    }

    #[test]
    fn regression_a_resumed_run_without_replay_does_not_burst_the_updates_it_missed() {
        let mut agent = pacing_agent();
        let taken: u64 = (0..200).filter_map(|_| agent.observe(transition())).map(|(_, n)| n).sum();
        // From the 64th transition on, one update every second step.
        assert_eq!((agent.learn_steps, taken), (68, 68));
        // The same counters in a fresh process with an empty buffer.
        let mut resumed = pacing_agent();
        (resumed.env_steps, resumed.learn_steps) = (200, 68);
        let per_call: Vec<u64> = (0..164).filter_map(|_| resumed.observe(transition())).map(|(_, n)| n).collect();
        assert!(per_call.iter().all(|&n| n == 1), "{per_call:?}");
        assert_eq!(resumed.learn_steps, 68 + 50);
    }

    #[test]
    fn transitions_stored_a_day_at_a_time_owe_the_updates_of_one_at_a_time() {
        // The learner beside EnergyPlus stores each day's transitions, then
        // takes what they owe; the pace must count from the step that
        // filled the buffer, inside a batch or not.
        let mut one_at_a_time = pacing_agent();
        let mut owed_after = Vec::new();
        for step in 1..=300 {
            one_at_a_time.observe(transition());
            owed_after.push((step, one_at_a_time.learn_steps));
        }
        // (transitions per batch): 1 is the in-turn learner.
        for batch in [1, 7, 64, 96, 300] {
            let mut batched = pacing_agent();
            for (step, expected) in &owed_after {
                batched.store(transition());
                if step % batch == 0 || *step == 300 {
                    batched.learn_owed();
                    assert_eq!(batched.learn_steps, *expected, "batches of {batch}, after {step} transitions");
                }
            }
        }
        // A buffer full before the batch (a resumed replay) counts from the
        // batch's first transition, as the in-turn learner does.
        let mut resumed = pacing_agent();
        (0..100).for_each(|_| resumed.replay.push(transition()));
        (resumed.env_steps, resumed.learn_steps) = (100, 18);
        (0..10).for_each(|_| resumed.store(transition()));
        resumed.learn_owed();
        assert_eq!(resumed.learn_steps, 18 + 5);
    }

    #[test]
    fn an_actor_acts_as_its_agent_did_when_it_last_caught_up() {
        let hp = Hyperparameters { batch_size: 8, learning_starts: 8, learning_rate: 0.05, ..tiny() };
        let mut agent = Agent::new(2, &[7, 5], Exploration::EpsilonGreedy, hp).unwrap();
        let probes: Vec<[f32; 2]> = (0..20).map(|i| [i as f32 / 10.0 - 1.0, (i % 7) as f32 / 3.0 - 1.0]).collect();
        let mut actor = Actor::of(&agent);
        let greedy = |act: &dyn Fn(&[f32]) -> Vec<usize>| probes.iter().map(|p| act(p)).collect::<Vec<_>>();
        let before = greedy(&|p| agent.greedy(p));
        assert_eq!(greedy(&|p| actor.greedy(p)), before);
        for i in 0..200 {
            agent.observe(Transition {
                state: probes[i % probes.len()].to_vec(),
                actions: vec![(i % 7) as i64, (i % 5) as i64],
                reward: if i % 7 == 3 { 1.0 } else { -1.0 },
                next_state: probes[(i + 1) % probes.len()].to_vec(),
                terminated: true,
                horizon: 1,
            });
            actor.count_step();
        }
        let after = greedy(&|p| agent.greedy(p));
        assert_ne!(after, before, "the agent learnt something");
        assert_eq!(greedy(&|p| actor.greedy(p)), before, "the actor keeps the weights it has");
        assert_eq!(actor.env_steps, agent.env_steps, "but counts the steps, for the exploration schedule");
        actor.catch_up(&agent);
        assert_eq!(greedy(&|p| actor.greedy(p)), after);
        // Exploring with the same noise, the two choose alike too.
        let (mut a, mut b) = (rand::rngs::StdRng::seed_from_u64(9), rand::rngs::StdRng::seed_from_u64(9));
        for probe in &probes {
            assert_eq!(actor.explore(probe, &mut a), agent.explore(probe, &mut b));
        }
    }

    /// A bandit with several branches: every step is a whole episode
    /// (terminated), and the reward is minus the mean normalised distance of
    /// each branch's action from its best one, so the best return is 0.
    fn learn_bandit(branch_sizes: &[usize], best: &[usize], exploration: Exploration, steps: usize) -> (Agent, f64) {
        let hp = Hyperparameters {
            trunk: [64, 64],
            branch_hidden: 32,
            learning_rate: 1e-3,
            batch_size: 32,
            learning_starts: 64,
            target_update_every: 50,
            buffer_capacity: 10_000,
            epsilon_steps: (steps / 2) as u64,
            seed: 11,
            ..Hyperparameters::default()
        };
        let mut agent = Agent::new(4, branch_sizes, exploration, hp).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let reward = |actions: &[usize]| -> f64 {
            let distance: f64 = actions
                .iter()
                .zip(best)
                .zip(branch_sizes)
                .map(|((&a, &b), &n)| (a as f64 - b as f64).abs() / (n - 1) as f64)
                .sum();
            -distance / best.len() as f64
        };
        let state = [0.2f32, 0.4, 0.6, 0.8];
        for _ in 0..steps {
            let actions = agent.explore(&state, &mut rng);
            agent.observe(Transition {
                state: state.to_vec(),
                actions: actions.iter().map(|&a| a as i64).collect(),
                reward: reward(&actions) as f32,
                next_state: state.to_vec(),
                terminated: true,
                horizon: 1,
            });
        }
        let greedy = agent.greedy(&state);
        let greedy_return = reward(&greedy);
        (agent, greedy_return)
    }

    #[test]
    fn bdq_finds_the_best_joint_action_of_a_branched_bandit() {
        // 11 × 9 × 7 = 693 joint actions; BDQ learns each branch on its own,
        // whether it explores with Gaussian noise or ε-greedy per branch.
        for exploration in [Exploration::Gaussian, Exploration::EpsilonGreedy] {
            let (agent, greedy_return) = learn_bandit(&[11, 9, 7], &[7, 2, 5], exploration, 1500);
            assert!(
                greedy_return >= -0.05,
                "{exploration:?}: greedy return {greedy_return} (optimum 0), greedy {:?}",
                agent.greedy(&[0.2, 0.4, 0.6, 0.8])
            );
        }
    }

    #[test]
    fn epsilon_greedy_explores_each_branch_on_its_own() {
        let hp = Hyperparameters { epsilon_start: 0.5, epsilon_end: 0.5, ..tiny() };
        let agent = Agent::new(2, &[50, 50], Exploration::EpsilonGreedy, hp).unwrap();
        let greedy = agent.greedy(&[0.1, 0.2]);
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let mut one_branch_only = 0;
        for _ in 0..400 {
            let moved: Vec<bool> =
                agent.explore(&[0.1, 0.2], &mut rng).iter().zip(&greedy).map(|(a, g)| a != g).collect();
            one_branch_only += usize::from(moved[0] != moved[1]);
        }
        // Independent branches at ε = 0.5 (and 49 of 50 random picks moving):
        // about half the steps move exactly one branch; joint ε-greedy, none.
        assert!((150..250).contains(&one_branch_only), "{one_branch_only} of 400");
    }

    #[test]
    fn epsilon_scale_sets_each_branchs_own_rate() {
        let hp =
            Hyperparameters { epsilon_start: 0.8, epsilon_end: 0.8, epsilon_scale: Some(vec![1.0, 0.0]), ..tiny() };
        let agent = Agent::new(2, &[50, 50], Exploration::EpsilonGreedy, hp.clone()).unwrap();
        let greedy = agent.greedy(&[0.1, 0.2]);
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut moved = [0; 2];
        for _ in 0..400 {
            for (d, (a, g)) in agent.explore(&[0.1, 0.2], &mut rng).iter().zip(&greedy).enumerate() {
                moved[d] += usize::from(a != g);
            }
        }
        assert!((260..370).contains(&moved[0]), "branch 0 moved {} of 400 times at ε 0.8", moved[0]);
        assert_eq!(moved[1], 0, "branch 1 has ε × 0 and never explores");
        for bad in [vec![1.0], vec![1.0, 1.5]] {
            let hp = Hyperparameters { epsilon_scale: Some(bad.clone()), ..hp.clone() };
            let error = Agent::new(2, &[50, 50], Exploration::EpsilonGreedy, hp).unwrap_err();
            assert!(error.to_string().contains("epsilon_scale"), "{bad:?}: {error}");
        }
    }

    #[test]
    fn ddqn_finds_the_best_action_of_a_single_branch() {
        let (agent, greedy_return) = learn_bandit(&[11], &[3], Exploration::EpsilonGreedy, 1500);
        assert!(
            greedy_return >= -0.05,
            "greedy return {greedy_return} (optimum 0), greedy {:?}",
            agent.greedy(&[0.2, 0.4, 0.6, 0.8])
        );
    }
}
