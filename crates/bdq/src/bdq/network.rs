//! The branching dueling network: a shared trunk, a state-value head and
//! one advantage branch per action dimension, and the double-Q targets.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use super::hyperparameters::Hyperparameters;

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
pub(super) fn layer(path: nn::Path<'_>, inputs: i64, outputs: i64) -> nn::Linear {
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
    pub(super) trunk: nn::Sequential,
    /// Per branch, the trunk of its own that `own_trunks` gives it.
    pub(super) own_trunks: Vec<Option<nn::Sequential>>,
    pub(super) value: nn::Sequential,
    pub(super) branches: Vec<nn::Sequential>,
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
