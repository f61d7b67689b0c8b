//! An agent as a building [`Policy`]: the state encoder in front, the action
//! space behind, and transitions stored and learnt from as the run goes.

use std::collections::VecDeque;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use octopus_building::{
    ActionConfig, ActionSpace, Actuation, AgentRules, Branch, Context, HourlyTemperature, Policy, RoleMap,
    StateEncoder, StateError, StateItem,
};
use octopus_control::ControlError;
use rand::SeedableRng;

use crate::bdq::{best_per_branch, Actor, Agent, LearnStats, Transition};

/// What one episode did, from the agent's side.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeStats {
    pub steps: u64,
    pub total_reward: f64,
    pub learn_steps: u64,
    /// The learner's own time: its updates (in turn, with the storing of
    /// each transition).
    pub learner_time: Duration,
    /// The time the episode stood still for the learner: all of
    /// `learner_time` when they take turns, what the actor waited for it
    /// when it runs beside EnergyPlus.
    pub learner_wait: Duration,
    pub mean_loss: f64,
}

/// Where the learner runs.
enum Learner {
    /// In turn with EnergyPlus: the updates a transition owes are taken as it
    /// arrives, before the next action is chosen.
    InTurn,
    /// On a thread of its own while EnergyPlus simulates, [`Beside::sync_steps`]
    /// transitions at a time.
    Beside(Box<Beside>),
}

/// The learner beside EnergyPlus, in lockstep with the actor so that a run
/// stays deterministic: while the actor collects a day of transitions with
/// the weights of the day before last's updates, the learner takes the
/// updates the last day's transitions owe. At each sync the actor hands the
/// new day over, waits for the learner to finish, and catches up with its
/// weights. The actor's weights are thus one sync behind the in-turn
/// learner's; the updates owed and taken are the same.
struct Beside {
    sync_steps: usize,
    actor: Actor,
    /// Transitions of the day being collected, not yet stored in the agent.
    collected: Vec<Transition>,
    /// The agent's updates running on the learner thread, if any.
    learning: Option<JoinHandle<(Agent, Learnt)>>,
    /// Run first on each learner thread: where the caller wants it (off
    /// the CPU that EnergyPlus and the actor are kept on).
    placement: Option<Placement>,
}

/// What a learner thread runs before it learns.
pub type Placement = std::sync::Arc<dyn Fn() + Send + Sync>;

/// What one batch of owed updates did, on the learner's thread.
struct Learnt {
    stats: Option<(LearnStats, u64)>,
    time: Duration,
}

fn learn_owed(mut agent: Agent) -> (Agent, Learnt) {
    let started = Instant::now();
    let stats = agent.learn_owed();
    (agent, Learnt { stats, time: started.elapsed() })
}

/// A training or greedy agent driving a building.
pub struct AgentPolicy {
    /// None only while the learner thread holds it, within an episode.
    agent: Option<Agent>,
    learner: Learner,
    encoder: StateEncoder,
    space: ActionSpace,
    training: bool,
    rng: rand::rngs::StdRng,
    previous: Option<(Vec<f32>, Vec<usize>)>,
    /// Steps whose n-step return is still being summed: state, actions,
    /// reward, oldest first; never more than `n_step − 1` between steps.
    pending: VecDeque<(Vec<f32>, Vec<usize>, f32)>,
    /// The agent's return settings, here because the agent may be away.
    n_step: usize,
    gamma: f32,
    /// What stands whatever the branches choose: the rule-based baseline
    /// for the actuators they leave alone, and the rules set below.
    rules: AgentRules,
    /// Branches whose choices are dropped before the rules: their actuators
    /// follow the rule book, as DDQN-HVAC's do (what one branch costs or
    /// saves, measured on a trained agent).
    ruled_branches: Vec<Branch>,
    stats: EpisodeStats,
    loss_sum: f64,
    on_step: Option<Box<dyn FnMut(u64) + Send>>,
    /// Further trained agents of the same shapes: greedy actions then
    /// maximise the mean of all their Q-values and the agent's (an
    /// ensemble); training leaves them alone.
    ensemble: Vec<Agent>,
}

/// Refuses a network's output that holds a NaN or an infinity (a damaged
/// checkpoint, a diverged training): the step fails, and the run's
/// fallback, where there is one, answers it.
fn finite_values(values: &[f32]) -> Result<(), ControlError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(at) => Err(ControlError::new(format!(
            "the agent's network gave {} for action value {at} of {}; its checkpoint may be damaged",
            values[at],
            values.len()
        ))),
    }
}

impl std::fmt::Debug for AgentPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentPolicy")
            .field("agent", &self.agent)
            .field("learner_beside", &matches!(self.learner, Learner::Beside(_)))
            .field("training", &self.training)
            .finish_non_exhaustive()
    }
}

/// The agent's view of a building: its state encoder and action space.
pub fn shapes(
    roles: &RoleMap,
    actions: ActionConfig,
    items: &[StateItem],
    history: usize,
) -> Result<(StateEncoder, ActionSpace), StateError> {
    Ok((StateEncoder::new(roles, items, history)?, ActionSpace::new(actions, roles)))
}

impl AgentPolicy {
    /// `seed` fixes this episode's exploration noise.
    pub fn new(agent: Agent, encoder: StateEncoder, space: ActionSpace, training: bool, seed: u64) -> AgentPolicy {
        AgentPolicy {
            n_step: agent.hp.n_step.max(1),
            gamma: agent.hp.gamma as f32,
            agent: Some(agent),
            learner: Learner::InTurn,
            encoder,
            space,
            training,
            rng: rand::rngs::StdRng::seed_from_u64(seed),
            previous: None,
            pending: VecDeque::new(),
            rules: AgentRules::default(),
            ruled_branches: Vec::new(),
            stats: EpisodeStats::default(),
            loss_sum: 0.0,
            on_step: None,
            ensemble: Vec::new(),
        }
    }

    /// Called after every decision with the number of decisions so far.
    pub fn on_step(&mut self, callback: impl FnMut(u64) + Send + 'static) {
        self.on_step = Some(Box::new(callback));
    }

    /// The rules that stand whatever the agent chooses (the lights'
    /// scheduled shutoff, the heating setback, the window lockout, the
    /// daylight floor): its branches then act where the rules allow, and the
    /// transitions keep each branch's own choice.
    pub fn set_rules(&mut self, rules: AgentRules) {
        self.rules = rules;
    }

    /// Hands `branches` to the rule book: their choices are dropped every
    /// step (`eval --rule-branch`). A branch the agent does not have is
    /// refused, with the branches it has.
    pub fn rule_branches(&mut self, branches: &[Branch]) -> Result<(), String> {
        let own: Vec<Branch> = self.space.branches.iter().map(|(branch, _)| *branch).collect();
        if let Some(missing) = branches.iter().find(|branch| !own.contains(branch)) {
            let names: Vec<&str> = own.iter().map(|branch| branch.name()).collect();
            return Err(format!("the agent has no {} branch (its branches: {})", missing.name(), names.join(", ")));
        }
        self.ruled_branches = branches.to_vec();
        Ok(())
    }

    /// Greedy actions then maximise the mean Q-value of the agent and
    /// `members`, which must have its state size and branches.
    pub fn set_ensemble(&mut self, members: Vec<Agent>) {
        let agent = self.agent();
        assert!(
            members.iter().all(|m| m.state_size == agent.state_size && m.branch_sizes == agent.branch_sizes),
            "an ensemble's members share the agent's shapes"
        );
        self.ensemble = members;
    }

    pub fn set_training(&mut self, training: bool, seed: u64) {
        self.training = training;
        self.rng = rand::rngs::StdRng::seed_from_u64(seed);
    }

    /// Runs the learner on a thread of its own beside EnergyPlus, catching
    /// the acting network up with it every `sync_steps` transitions (0: in
    /// turn, as before each action). Between episodes the agent is always
    /// here, whichever the learner.
    pub fn set_learner_beside(&mut self, sync_steps: usize) {
        self.learner = match sync_steps {
            0 => Learner::InTurn,
            sync_steps => Learner::Beside(Box::new(Beside {
                sync_steps,
                actor: Actor::of(self.agent()),
                collected: Vec::with_capacity(sync_steps),
                learning: None,
                placement: None,
            })),
        };
    }

    /// Has every learner thread beside EnergyPlus run `placement` first
    /// (pinning it to some CPUs, say). No effect on a learner in turn.
    pub fn set_learner_placement(&mut self, placement: Placement) {
        if let Learner::Beside(beside) = &mut self.learner {
            beside.placement = Some(placement);
        }
    }

    /// The agent. Between episodes (after `end_of_episode`) it is always
    /// here; within one, the learner beside EnergyPlus may hold it.
    pub fn agent(&self) -> &Agent {
        self.agent.as_ref().expect("the agent is here between episodes")
    }

    pub fn agent_mut(&mut self) -> &mut Agent {
        self.agent.as_mut().expect("the agent is here between episodes")
    }

    /// Stores the oldest pending step as one transition to `next_state`,
    /// with the discounted sum of the rewards pending after it.
    fn store_oldest_pending(&mut self, next_state: &[f32]) {
        let reward = discounted_sum(self.pending.iter().map(|(_, _, r)| *r), self.gamma);
        let horizon = self.pending.len() as u32;
        let (state, actions, _) = self.pending.pop_front().expect("a pending step");
        let transition = Transition {
            state,
            actions: actions.iter().map(|&a| a as i64).collect(),
            reward,
            next_state: next_state.to_vec(),
            // Nothing ends the building's task: the end of a run period is
            // a truncation, and the target bootstraps.
            terminated: false,
            horizon,
        };
        match &mut self.learner {
            Learner::InTurn => {
                let started = Instant::now();
                let learnt = self.agent.as_mut().expect("the agent is here in turn").observe(transition);
                let took = started.elapsed();
                self.count_learnt(learnt, took);
                self.stats.learner_wait += took;
            }
            Learner::Beside(beside) => {
                beside.collected.push(transition);
                beside.actor.count_step();
                if beside.collected.len() >= beside.sync_steps {
                    self.sync(true);
                }
            }
        }
    }

    fn count_learnt(&mut self, learnt: Option<(LearnStats, u64)>, time: Duration) {
        if let Some((learnt, updates)) = learnt {
            self.stats.learn_steps += updates;
            self.loss_sum += learnt.loss * updates as f64;
        }
        self.stats.learner_time += time;
    }

    /// Beside EnergyPlus: waits for the learner, hands it the collected day
    /// and, when `in_background`, catches the actor up with it and lets it
    /// learn from the day on its thread; otherwise learns here and then
    /// catches the actor up (the end of an episode, after which the agent
    /// stays here).
    fn sync(&mut self, in_background: bool) {
        let Learner::Beside(beside) = &mut self.learner else { return };
        let waiting = Instant::now();
        let finished = beside.learning.take().map(|learning| {
            // A panic in the learner (a libtorch error) surfaces here as its own.
            let (agent, learnt) = learning.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            self.agent = Some(agent);
            learnt
        });
        let mut agent = self.agent.take().expect("the agent is back from the learner");
        for transition in beside.collected.drain(..) {
            agent.store(transition);
        }
        let here = if in_background {
            beside.actor.catch_up(&agent);
            let placement = beside.placement.clone();
            beside.learning = Some(
                std::thread::Builder::new()
                    .name("octopus-learner".into())
                    .spawn(move || {
                        if let Some(place) = placement {
                            place();
                        }
                        learn_owed(agent)
                    })
                    .expect("a learner thread starts"),
            );
            None
        } else {
            let (agent, learnt) = learn_owed(agent);
            beside.actor.catch_up(&agent);
            self.agent = Some(agent);
            Some(learnt)
        };
        self.stats.learner_wait += waiting.elapsed();
        for learnt in [finished, here].into_iter().flatten() {
            self.count_learnt(learnt.stats, learnt.time);
        }
    }

    /// The statistics of the episode so far, and a fresh start for the next.
    pub fn take_stats(&mut self) -> EpisodeStats {
        let mut stats = std::mem::take(&mut self.stats);
        stats.mean_loss = if stats.learn_steps > 0 { self.loss_sum / stats.learn_steps as f64 } else { 0.0 };
        self.loss_sum = 0.0;
        stats
    }

    /// This episode's weather, for the one-hour-ahead state item.
    pub fn set_forecast(&mut self, forecast: Option<HourlyTemperature>) {
        self.encoder.set_forecast(forecast);
    }

    /// The encoded state and each branch's choice of the last decision,
    /// before the rules made anything of them (tests that check a choice
    /// against the agents' own values).
    pub fn last_decision(&self) -> Option<(&[f32], &[usize])> {
        self.previous.as_ref().map(|(state, indices)| (state.as_slice(), indices.as_slice()))
    }

    pub fn encoder(&self) -> &StateEncoder {
        &self.encoder
    }

    pub fn space(&self) -> &ActionSpace {
        &self.space
    }
}

impl AgentPolicy {
    /// Each branch's action index for `state`: greedy, or explored while
    /// training. The network's values are looked at first, on every path: a
    /// NaN never wins a comparison, so a broken network (a damaged
    /// checkpoint, a learner that diverged) would otherwise act on its first
    /// levels without a word.
    fn choose(&mut self, state: &[f32]) -> Result<Vec<usize>, ControlError> {
        let agent = self.agent.as_ref();
        Ok(match (&self.learner, self.training) {
            (Learner::InTurn, false) if !self.ensemble.is_empty() => {
                let agent = agent.expect("the agent is here in turn");
                let mut sum = agent.advantages(state);
                for member in &self.ensemble {
                    for (total, value) in sum.iter_mut().zip(member.advantages(state)) {
                        *total += value;
                    }
                }
                finite_values(&sum)?;
                best_per_branch(&sum, &agent.branch_sizes)
            }
            (Learner::InTurn, training) => {
                let agent = agent.expect("the agent is here in turn");
                let advantages = agent.advantages(state);
                finite_values(&advantages)?;
                let greedy = best_per_branch(&advantages, &agent.branch_sizes);
                if training {
                    agent.explore_around(&greedy, &mut self.rng)
                } else {
                    greedy
                }
            }
            (Learner::Beside(beside), training) => {
                let advantages = beside.actor.advantages(state);
                finite_values(&advantages)?;
                let greedy = best_per_branch(&advantages, beside.actor.branch_sizes());
                if training {
                    beside.actor.explore_around(&greedy, &mut self.rng)
                } else {
                    greedy
                }
            }
        })
    }
}

impl Policy for AgentPolicy {
    fn act(&mut self, context: &Context<'_>) -> Result<Actuation, ControlError> {
        let state: Vec<f32> =
            self.encoder.push(&context.observation, context.clock).into_iter().map(|v| v as f32).collect();
        if let Some(reward) = context.reward {
            self.stats.steps += 1;
            self.stats.total_reward += reward.reward;
            if let (true, Some((previous_state, actions))) = (self.training, self.previous.take()) {
                self.pending.push_back((previous_state, actions, reward.reward as f32));
                if self.pending.len() >= self.n_step {
                    self.store_oldest_pending(&state);
                }
            }
        }
        let indices = match self.choose(&state) {
            Ok(indices) => indices,
            Err(error) => {
                // The rule book answers this step (the controller's
                // fallback), with an action the agent did not choose: the
                // returns still summing end here, bootstrapping from this
                // state, as at the end of a run period.
                while !self.pending.is_empty() {
                    self.store_oldest_pending(&state);
                }
                return Err(error);
            }
        };
        // The transition keeps each branch's own choice, not what the rules
        // made of it: outside office hours the lighting branch changes
        // nothing under the shutoff, and the setpoint choices above the
        // setback's cap change nothing outside the HVAC hours, so they learn
        // no preference there.
        let mut chosen = self.space.actuation(&indices);
        for branch in &self.ruled_branches {
            branch.unset(&mut chosen);
        }
        let actuation = self.rules.apply(context, &chosen)?;
        self.previous = Some((state, indices));
        if let Some(callback) = self.on_step.as_mut() {
            callback(self.stats.steps);
        }
        Ok(actuation)
    }

    fn end_of_episode(&mut self) {
        self.rules.reset();
        // The run period's end truncates the steps still summing their
        // returns: each is stored with the rewards it has, bootstrapping
        // from the last state seen.
        if let Some((last_state, _)) = self.previous.take() {
            while !self.pending.is_empty() {
                self.store_oldest_pending(&last_state);
            }
        }
        self.pending.clear();
        self.sync(false);
        self.encoder.reset();
    }
}

/// `r_0 + γ r_1 + γ² r_2 + …`: an n-step return's reward part.
pub fn discounted_sum(rewards: impl DoubleEndedIterator<Item = f32>, gamma: f32) -> f32 {
    rewards.rev().fold(0.0, |sum, reward| reward + gamma * sum)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn n_step_rewards_are_discounted_from_the_first() {
        let cases: [(&[f32], f32, f32); 4] =
            [(&[], 0.9, 0.0), (&[2.0], 0.9, 2.0), (&[1.0, 1.0, 1.0], 0.5, 1.75), (&[0.0, 0.0, 4.0], 0.5, 1.0)];
        for (rewards, gamma, expected) in cases {
            assert_eq!(discounted_sum(rewards.iter().copied(), gamma), expected, "{rewards:?}");
        }
    }
}
