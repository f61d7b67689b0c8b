//! The learner: online and target networks, the optimiser, prioritized
//! replay and the counters; one learning step from the target to the update.

use tch::nn;
use tch::{Device, Kind, Tensor};

use octopus_replay::{BetaSchedule, PrioritizedReplay};

use super::hyperparameters::{Exploration, Hyperparameters};
use super::network::{averaged_double_q_target, independent_double_q_targets, Network};
use super::optimiser::{flush_subnormals_to_zero, Adam};
use super::seed::SeedMix;
use crate::transitions::{Transition, TransitionSlots};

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
    pub(super) online_store: nn::VarStore,
    pub(super) target_store: nn::VarStore,
    pub(super) online: Network,
    pub(super) target: Network,
    pub(super) optimizer: Adam,
    pub replay: PrioritizedReplay<Transition, TransitionSlots>,
    /// Transitions observed and learning steps taken, over all episodes.
    pub env_steps: u64,
    pub learn_steps: u64,
    /// Environment and learning steps when this process's replay first
    /// held enough to learn: the replay ratio counts from here, so a run
    /// resumed without its replay does not owe the updates it could not
    /// take while the buffer refilled.
    pub(super) pace_from: Option<(u64, u64)>,
    /// Transitions stored since the last [`Agent::learn_owed`].
    pub(super) unlearnt: u64,
    /// Online weights kept fixed (`freeze`): learning updates the others.
    pub(super) frozen: Vec<String>,
    pub(super) device: Device,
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
