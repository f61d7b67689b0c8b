//! What the agent commands share: the two agents, their action spaces, the
//! state layout, and loading a trained agent as a greedy policy.

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use octopus_bdq::checkpoint;
use octopus_bdq::policy::shapes;
use octopus_bdq::{AgentPolicy, Exploration};
use octopus_building::{ActionConfig, StateItem};

use crate::config::{Model, TrainingEntry};

/// The state items a `[training] state` list names.
pub fn state_items(names: &[String]) -> Result<Vec<StateItem>> {
    octopus_building::state_items(names).context("[training] state")
}

/// The two agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Bdq,
    DdqnHvac,
}

impl Kind {
    pub fn parse(name: &str) -> Result<Kind> {
        match name {
            "bdq" => Ok(Kind::Bdq),
            "ddqn-hvac" => Ok(Kind::DdqnHvac),
            other => bail!("unknown agent {other:?} (bdq or ddqn-hvac)"),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::Bdq => "bdq",
            Kind::DdqnHvac => "ddqn-hvac",
        }
    }

    pub fn exploration(self) -> Exploration {
        match self {
            Kind::Bdq => Exploration::Gaussian,
            Kind::DdqnHvac => Exploration::EpsilonGreedy,
        }
    }

    /// DDQN-HVAC controls the setpoint alone; the rest follows the
    /// rule-based baseline (lights on schedule, blind and window closed).
    pub fn branches(self, training: &TrainingEntry) -> Vec<String> {
        match self {
            Kind::Bdq => training.branches.clone(),
            Kind::DdqnHvac => vec!["hvac".into()],
        }
    }
}

/// The action space of `branches` with `levels` per branch (hvac, lighting,
/// blind, window), over the paper's ranges.
pub fn action_config(branches: &[String], levels: [usize; 4]) -> Result<ActionConfig> {
    let names = ["hvac", "lighting", "blind", "window"];
    ensure!(levels.iter().all(|&n| n >= 2), "[training] levels must be at least 2 per branch, not {levels:?}");
    let mut config = ActionConfig { branches: [false; 4], ..ActionConfig::default() };
    let [hvac, lighting, blind, window] = levels;
    config.hvac.count = hvac;
    config.lighting.count = lighting;
    config.blind.count = blind;
    config.window.count = window;
    for branch in branches {
        let index = names
            .iter()
            .position(|n| n == branch)
            .with_context(|| format!("unknown branch {branch:?} (known: {})", names.join(", ")))?;
        config.branches[index] = true;
    }
    Ok(config)
}

/// The greedy policy of a saved agent, for `run --controller agent` and `eval`.
pub fn greedy_policy(dir: &Path, model: &Model) -> Result<(AgentPolicy, String)> {
    let (agent, state) =
        checkpoint::load(dir).with_context(|| format!("cannot load the agent in {}", dir.display()))?;
    let items = state_items(&state.state_items)
        .with_context(|| format!("the agent in {} names a state item this version does not know", dir.display()))?;
    let (encoder, space) = shapes(&model.roles, action_config(&state.branches, state.levels)?, &items, state.history)
        .with_context(|| format!("the agent in {} does not fit {}", dir.display(), model.name))?;
    let names: Vec<&str> = encoder.items().iter().map(|item| item.name()).collect();
    ensure!(
        names == state.state_items && encoder.len() == state.state_size && space.sizes() == state.branch_sizes,
        "the agent in {} was trained on another building or state layout: state items [{}] ({} values with \
         history {}) and branches {:?}; {} gives [{}] ({} values) and branches {:?}",
        dir.display(),
        state.state_items.join(", "),
        state.state_size,
        state.history,
        state.branch_sizes,
        model.name,
        names.join(", "),
        encoder.len(),
        space.sizes()
    );
    let mut policy = AgentPolicy::new(agent, encoder, space, false, 0);
    policy.set_lights_scheduled_shutoff(state.lights_scheduled_shutoff);
    Ok((policy, state.kind))
}
