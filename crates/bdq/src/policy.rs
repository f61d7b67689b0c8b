//! An agent as a building [`Policy`]: the state encoder in front, the action
//! space behind, and transitions stored and learnt from as the run goes.

use std::time::{Duration, Instant};

use octopus_building::{
    ActionConfig, ActionSpace, Actuation, Actuator, Context, HourlyTemperature, Policy, RoleMap, RuleBased,
    StateEncoder, StateError, StateItem,
};
use octopus_control::ControlError;
use rand::SeedableRng;

use crate::bdq::{Agent, Transition};

/// What one episode did, from the agent's side.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeStats {
    pub steps: u64,
    pub total_reward: f64,
    pub learn_steps: u64,
    pub learner_time: Duration,
    pub mean_loss: f64,
}

/// A training or greedy agent driving a building.
pub struct AgentPolicy {
    pub agent: Agent,
    encoder: StateEncoder,
    space: ActionSpace,
    training: bool,
    rng: rand::rngs::StdRng,
    previous: Option<(Vec<f32>, Vec<usize>)>,
    /// Actuators the agent's branches leave alone follow the rule-based
    /// baseline (lights on the office schedule, blind and window closed), as
    /// the paper sets its baselines.
    baseline: RuleBased,
    stats: EpisodeStats,
    loss_sum: f64,
    on_step: Option<Box<dyn FnMut(u64) + Send>>,
}

impl std::fmt::Debug for AgentPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AgentPolicy")
            .field("agent", &self.agent)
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
            agent,
            encoder,
            space,
            training,
            rng: rand::rngs::StdRng::seed_from_u64(seed),
            previous: None,
            baseline: RuleBased::default(),
            stats: EpisodeStats::default(),
            loss_sum: 0.0,
            on_step: None,
        }
    }

    /// Called after every decision with the number of decisions so far.
    pub fn on_step(&mut self, callback: impl FnMut(u64) + Send + 'static) {
        self.on_step = Some(Box::new(callback));
    }

    pub fn set_training(&mut self, training: bool, seed: u64) {
        self.training = training;
        self.rng = rand::rngs::StdRng::seed_from_u64(seed);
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

    pub fn encoder(&self) -> &StateEncoder {
        &self.encoder
    }

    pub fn space(&self) -> &ActionSpace {
        &self.space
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
                let started = Instant::now();
                let learnt = self.agent.observe(Transition {
                    state: previous_state,
                    actions: actions.iter().map(|&a| a as i64).collect(),
                    reward: reward.reward as f32,
                    next_state: state.clone(),
                    // Nothing ends the building's task: the end of a run
                    // period is a truncation, and the target bootstraps.
                    terminated: false,
                });
                if let Some(learnt) = learnt {
                    self.stats.learn_steps += 1;
                    self.loss_sum += learnt.loss;
                }
                self.stats.learner_time += started.elapsed();
            }
        }
        let indices = if self.training { self.agent.explore(&state, &mut self.rng) } else { self.agent.greedy(&state) };
        let mut actuation = self.baseline.act(context)?;
        let chosen = self.space.actuation(&indices);
        for role in Actuator::ALL {
            if let Some(value) = chosen.get(role) {
                actuation.set(role, value);
            }
        }
        self.previous = Some((state, indices));
        if let Some(callback) = self.on_step.as_mut() {
            callback(self.stats.steps);
        }
        Ok(actuation)
    }

    fn end_of_episode(&mut self) {
        self.encoder.reset();
        self.previous = None;
    }
}
