//! Octopus's agent commands: `train`, `eval` and `compare`, and `run` or
//! `serve` with a trained agent. This is the one part of the command that
//! links libtorch; the `octopus` binary, which does not, hands these
//! commands to the `octopus-agents` binary built from this crate.
//!
//! Here live what the agent commands share: the two agents, their action
//! spaces, the hyperparameters read from `[agent]`, and a trained agent
//! loaded as a greedy policy (registered with the `octopus` library, which
//! knows no agent).

pub mod evaluate;
pub mod events;
pub mod train;

use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use octopus_bdq::checkpoint;
use octopus_bdq::policy::shapes;
use octopus_bdq::{AgentPolicy, Exploration, Hyperparameters};
use octopus_building::{Branch, HourlyTemperature, Policy};
use octopus_env::config::{state_items, ConfigFile, Model, TrainingEntry};
use serde::Deserialize as _;

/// Runs a parsed command line with the agents available: the agent commands
/// here, every other command through the `octopus` library.
pub async fn run(cli: octopus::Cli) -> Result<()> {
    register();
    match cli.command {
        octopus::Command::Train(args) => train::command(args).await,
        octopus::Command::Eval(args) => evaluate::eval_command(args).await,
        octopus::Command::Compare(args) => evaluate::compare_command(args).await,
        octopus::Command::Export(args) => export(&args),
        octopus::Command::Ensemble(args) => write_ensemble(&args.out, &args.members),
        command => octopus::run_command(command).await,
    }
}

/// Lets the `octopus` library run trained agents (`run --controller bdq`,
/// `ControllerEntry::Agent`); idempotent.
pub fn register() {
    octopus_env::simulation::register_agent_loader(load_greedy);
}

fn load_greedy(
    checkpoint: &Path,
    rule_branches: &[String],
    model: &Model,
    forecast: Option<&HourlyTemperature>,
) -> Result<(Box<dyn Policy>, String)> {
    let (mut policy, kind) = greedy_policy(checkpoint, model)?;
    policy.set_forecast(forecast.cloned());
    let mut label = format!("{kind} ({})", checkpoint.display());
    if !rule_branches.is_empty() {
        let branches = rule_branches
            .iter()
            .map(|name| octopus_env::config::branch(name).context("--rule-branch"))
            .collect::<Result<Vec<Branch>>>()?;
        policy.rule_branches(&branches).map_err(|why| anyhow::anyhow!("--rule-branch: {why}"))?;
        label.push_str(&format!(", {} by the rule book", rule_branches.join(" and ")));
    }
    Ok((Box::new(policy), label))
}

/// `octopus export`: the checkpoint's greedy network as TorchScript. The
/// file maps a `[batch, state]` float32 state (the encoder's, as
/// `OctopusEnv(normalized_observation=True)` gives it) to each branch's
/// advantages side by side, `[batch, Σ n_d]`; a branch's greedy action is
/// its largest (the first of equals), as here.
fn export(args: &octopus::cli::ExportArgs) -> Result<()> {
    let (agent, state) = checkpoint::load(&args.checkpoint)
        .with_context(|| format!("cannot load the agent in {}", args.checkpoint.display()))?;
    agent.export_greedy(&args.out).with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "octopus export: {} agent ({} state values, branches {:?}) written to {}",
        state.kind,
        state.state_size,
        state.branch_sizes,
        args.out.display()
    );
    Ok(())
}

/// The `[agent]` table of a configuration as hyperparameters; the defaults
/// without one.
pub fn hyperparameters(config: &ConfigFile) -> Result<Hyperparameters> {
    match &config.agent {
        None => Ok(Hyperparameters::default()),
        Some(table) => Hyperparameters::deserialize(toml::Value::Table(table.clone())).context("invalid [agent]"),
    }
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

pub use octopus_env::config::action_config;

/// An ensemble's file in its folder: `members = ["DIR", ...]`, checkpoint
/// folders relative to it.
pub const ENSEMBLE_FILE: &str = "ensemble.toml";

#[derive(Debug, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
struct EnsembleFile {
    members: Vec<std::path::PathBuf>,
}

/// Writes `out/ensemble.toml` naming `members` (as absolute paths, so that
/// the file reads the same wherever it is copied from), once every member
/// loads and is trained like the first; nothing is written otherwise.
pub fn write_ensemble(out: &Path, members: &[std::path::PathBuf]) -> Result<()> {
    let Some((first, rest)) = members.split_first() else { bail!("an ensemble needs members") };
    let state =
        |dir: &Path| checkpoint::read_state(dir).with_context(|| format!("cannot read the agent in {}", dir.display()));
    let reference = trained_alike(&state(first)?);
    for member in rest {
        let differences = differences(&trained_alike(&state(member)?), &reference);
        ensure!(
            differences.is_empty(),
            "the ensemble's member {} was not trained like {}: {}",
            member.display(),
            first.display(),
            differences.join(", ")
        );
    }
    let members = members
        .iter()
        .map(|member| member.canonicalize().with_context(|| format!("cannot resolve {}", member.display())))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let file = out.join(ENSEMBLE_FILE);
    let count = members.len();
    std::fs::write(&file, toml::to_string(&EnsembleFile { members })?)
        .with_context(|| format!("cannot write {}", file.display()))?;
    println!("octopus ensemble: {count} members in {}", file.display());
    Ok(())
}

/// A checkpoint's state without what tells members of one ensemble apart
/// (their seed, their counters, where each started from).
fn trained_alike(state: &checkpoint::CheckpointState) -> checkpoint::CheckpointState {
    let mut state = state.clone();
    (state.hyperparameters.seed, state.env_steps, state.learn_steps, state.episodes, state.optimizer_steps) =
        Default::default();
    state.warm_started_from = None;
    state
}

/// The greedy policy of a saved agent, for `run --controller agent` and
/// `eval`; of an ensemble when `dir` holds an `ensemble.toml`: the greedy
/// actions of its members' mean Q-values, members trained alike (kind,
/// building, state, actions and the rules around them).
pub fn greedy_policy(dir: &Path, model: &Model) -> Result<(AgentPolicy, String)> {
    let file = dir.join(ENSEMBLE_FILE);
    if !file.exists() {
        return single_greedy_policy(dir, model).map(|(policy, state)| (policy, state.kind));
    }
    let text = std::fs::read_to_string(&file).with_context(|| format!("cannot read {}", file.display()))?;
    let ensemble: EnsembleFile = toml::from_str(&text).with_context(|| format!("invalid {}", file.display()))?;
    let Some((first, rest)) = ensemble.members.split_first() else {
        bail!("{} names no members", file.display());
    };
    let (mut policy, first_state) = single_greedy_policy(&dir.join(first), model)?;
    let reference = trained_alike(&first_state);
    let mut members = Vec::with_capacity(rest.len());
    for member in rest {
        let path = dir.join(member);
        let (agent, state) =
            checkpoint::load(&path).with_context(|| format!("cannot load the agent in {}", path.display()))?;
        let differences = differences(&trained_alike(&state), &reference);
        ensure!(
            differences.is_empty(),
            "the ensemble's member {} was not trained like {}: {}",
            path.display(),
            dir.join(first).display(),
            differences.join(", ")
        );
        members.push(agent);
    }
    policy.set_ensemble(members);
    Ok((policy, format!("{} ensemble of {}", first_state.kind, ensemble.members.len())))
}

/// What two checkpoints' states record differently, one `name: this
/// against that` per field (nested hyperparameters by their own names).
fn differences(state: &checkpoint::CheckpointState, other: &checkpoint::CheckpointState) -> Vec<String> {
    fn fields(state: &checkpoint::CheckpointState) -> serde_json::Map<String, serde_json::Value> {
        let mut fields = match serde_json::to_value(state).expect("a checkpoint state serialises") {
            serde_json::Value::Object(fields) => fields,
            _ => unreachable!("a checkpoint state is a struct"),
        };
        if let Some(serde_json::Value::Object(hyperparameters)) = fields.remove("hyperparameters") {
            fields.extend(hyperparameters);
        }
        fields
    }
    let (mut these, mut those) = (fields(state), fields(other));
    // The rules by their own names, as `[training.rules]` writes them.
    these.remove("rules");
    those.remove("rules");
    let mut names: Vec<&String> = these.keys().chain(those.keys()).collect();
    names.sort();
    names.dedup();
    let shown = |value: Option<&serde_json::Value>| value.map_or("none".to_owned(), |value| value.to_string());
    let rules = state
        .rules
        .differences(&other.rules)
        .into_iter()
        .map(|(name, this, that)| format!("{name}: {this} against {that}"));
    names
        .into_iter()
        .filter(|name| these.get(*name) != those.get(*name))
        .map(|name| format!("{name}: {} against {}", shown(these.get(name)), shown(those.get(name))))
        .chain(rules)
        .collect()
}

/// One saved agent's greedy policy, with the state its checkpoint records.
fn single_greedy_policy(dir: &Path, model: &Model) -> Result<(AgentPolicy, checkpoint::CheckpointState)> {
    let (agent, state) =
        checkpoint::load(dir).with_context(|| format!("cannot load the agent in {}", dir.display()))?;
    let items = state_items(&state.state_items)
        .with_context(|| format!("the agent in {} names a state item this version does not know", dir.display()))?;
    let (encoder, space) =
        shapes(&model.roles, action_config(&state.branches, state.levels, state.window_range)?, &items, state.history)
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
    policy.set_rules(state.rules.agent_rules(model.design_illuminance_lux));
    Ok((policy, state))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_levels_spread_over_its_range() {
        let config = action_config(&["window".into()], [33, 9, 9, 5], [0.0, 0.25]).unwrap();
        let openings: Vec<f64> = (0..5).map(|i| config.window.value(i)).collect();
        assert_eq!(openings, [0.0, 0.0625, 0.125, 0.1875, 0.25]);
        assert_eq!(config.window.nearest(1.0), 4, "an opening past the range is its highest level");
        let paper = action_config(&["window".into()], [33, 9, 9, 5], [0.0, 1.0]).unwrap();
        assert_eq!(paper.window.value(4), 1.0);
    }

    #[test]
    fn a_window_range_outside_zero_to_one_or_empty_is_refused() {
        for range in [[0.3, 0.2], [0.5, 0.5], [-0.1, 0.5], [0.0, 1.5], [f64::NAN, 0.5]] {
            let error = action_config(&["window".into()], [33, 9, 9, 5], range).unwrap_err().to_string();
            assert!(error.contains("window_range"), "{range:?}: {error}");
        }
    }
}
