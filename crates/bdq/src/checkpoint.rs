//! Checkpoints: both networks' weights, the counters, the hyperparameters and
//! the shapes, written atomically (a new folder renamed over the old one),
//! and optionally the replay buffer.
//!
//! Adam's moment estimates travel too (`adam.ot`, with its step count in
//! `state.json`), so a resumed run continues the optimiser where it was.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use octopus_building::{rules_of_state, Rules};
use serde::{Deserialize, Serialize};

use crate::bdq::{Agent, Exploration, Hyperparameters, Transition};

/// What a checkpoint records besides the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointState {
    pub kind: String,
    pub hyperparameters: Hyperparameters,
    pub exploration: Exploration,
    pub state_size: usize,
    pub branch_sizes: Vec<usize>,
    /// The building-level branches (hvac, lighting, blind, window) controlled.
    pub branches: Vec<String>,
    /// Levels per branch in the order hvac, lighting, blind, window (all
    /// four, controlled or not); checkpoints written before levels could be
    /// chosen hold the paper's.
    #[serde(default = "paper_levels")]
    pub levels: [usize; 4],
    /// The window branch's lowest and highest opening fraction (`[training]
    /// window_range`); checkpoints written before it could be chosen span
    /// the paper's 0–1.
    #[serde(default = "paper_window_range")]
    pub window_range: [f64; 2],
    pub history: usize,
    /// The state items, by name, in order; checkpoints written before the
    /// state could be chosen hold the paper's fifteen.
    #[serde(default = "paper_state_items")]
    pub state_items: Vec<String>,
    /// The rules the agent's choices acted under (`[training.rules]`);
    /// greedy runs apply the same. States written before the rules were one
    /// value hold them as flat keys, which [`read_state`] reads.
    #[serde(default)]
    pub rules: Rules,
    pub env_steps: u64,
    pub learn_steps: u64,
    /// Episodes completed when the checkpoint was written.
    pub episodes: u64,
    /// Adam's step count (its bias correction); 0 in checkpoints written
    /// before Adam's state was saved.
    #[serde(default)]
    pub optimizer_steps: i64,
    /// The trained agent this one started from (`[training] warm_start`),
    /// as `KIND of EPISODES episodes in DIR`; None when it started afresh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_started_from: Option<String>,
    /// Online weights kept fixed while learning (`[training]
    /// warm_start_frozen`), by name; reloaded agents keep them fixed too.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frozen: Vec<String>,
}

/// The paper's window openings: closed to fully open.
pub fn paper_window_range() -> [f64; 2] {
    let window = octopus_building::ActionConfig::default().window;
    [window.low, window.high]
}

/// The paper's 66 setpoints and 33 levels of each other branch.
pub fn paper_levels() -> [usize; 4] {
    octopus_building::ActionConfig::default().levels()
}

fn paper_state_items() -> Vec<String> {
    octopus_building::StateItem::paper().into_iter().map(|item| item.name().to_owned()).collect()
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{what} {}", path.display())]
    Io { what: &'static str, path: PathBuf, source: io::Error },
    #[error("{} is not a checkpoint: {reason}", path.display())]
    Invalid { path: PathBuf, reason: String },
    #[error("libtorch failed on {}", path.display())]
    Torch { path: PathBuf, source: tch::TchError },
}

const STATE: &str = "state.json";
const ONLINE: &str = "online.ot";
const TARGET: &str = "target.ot";
const ADAM: &str = "adam.ot";
const REPLAY: &str = "replay.jsonl";
/// Beside the replay buffer, what its sampling depends on: the next slot
/// and the highest priority (JSON), and the sum-tree's nodes (f64,
/// little-endian). Without them a resumed run replays every transition at
/// one priority and overwrites from the wrong slot once the buffer is full.
const SAMPLING: &str = "replay-sampling.json";
const TREE: &str = "replay-tree.bin";

#[derive(serde::Serialize, serde::Deserialize)]
struct SamplingFile {
    next: usize,
    max_priority: f64,
}

/// Writes `dir` (replacing it whole, never half): the weights, `state`, and
/// the replay buffer when `with_replay`.
fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(io::Error) -> CheckpointError + 'a {
    move |source| CheckpointError::Io { what, path: path.to_owned(), source }
}

pub fn save(dir: &Path, agent: &mut Agent, state: &CheckpointState, with_replay: bool) -> Result<(), CheckpointError> {
    save_with(dir, agent, state, with_replay, write_synced)
}

/// Writes a file and flushes it to the disk, so that a checkpoint moved
/// into place is one that is there.
fn write_synced(path: &Path, bytes: &[u8]) -> io::Result<()> {
    use std::io::Write as _;
    let mut file = fs::File::create(path)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// [`save`] with the writer of its JSON files given, so that tests can make
/// the disk fill up half-way.
fn save_with(
    dir: &Path,
    agent: &mut Agent,
    state: &CheckpointState,
    with_replay: bool,
    write: impl Fn(&Path, &[u8]) -> io::Result<()>,
) -> Result<(), CheckpointError> {
    let staging = dir.with_extension("partial");
    let result = stage(&staging, agent, state, with_replay, write);
    if result.is_err() {
        // Whatever was staged goes; the checkpoint in place stays as it was.
        let _ = fs::remove_dir_all(&staging);
    }
    result?;
    replace(dir, &staging)
}

fn stage(
    staging: &Path,
    agent: &mut Agent,
    state: &CheckpointState,
    with_replay: bool,
    write: impl Fn(&Path, &[u8]) -> io::Result<()>,
) -> Result<(), CheckpointError> {
    if staging.exists() {
        fs::remove_dir_all(staging).map_err(io("cannot clear", staging))?;
    }
    fs::create_dir_all(staging).map_err(io("cannot create", staging))?;
    let (online, target, adam) = agent.stores_mut();
    for (store, file) in [(&*online, ONLINE), (&*target, TARGET), (&*adam, ADAM)] {
        let path = staging.join(file);
        store.save(&path).map_err(|source| CheckpointError::Torch { path: path.clone(), source })?;
    }
    let path = staging.join(STATE);
    let text = serde_json::to_string_pretty(state).expect("the checkpoint state serialises");
    write(&path, text.as_bytes()).map_err(io("cannot write", &path))?;
    if with_replay {
        let path = staging.join(REPLAY);
        let mut text = String::new();
        for transition in agent.replay.slots().iter() {
            text.push_str(&serde_json::to_string(&transition).expect("a transition serialises"));
            text.push('\n');
        }
        write(&path, text.as_bytes()).map_err(io("cannot write", &path))?;
        let sampling = agent.replay.sampling_state();
        let path = staging.join(SAMPLING);
        let file = SamplingFile { next: sampling.next, max_priority: sampling.max_priority };
        let text = serde_json::to_string(&file).expect("the sampling state serialises");
        write(&path, text.as_bytes()).map_err(io("cannot write", &path))?;
        let path = staging.join(TREE);
        let bytes: Vec<u8> = sampling.nodes.iter().flat_map(|node| node.to_le_bytes()).collect();
        write(&path, &bytes).map_err(io("cannot write", &path))?;
    }
    Ok(())
}

/// Moves the staged checkpoint into place: the old one aside first, so that
/// at every moment one whole checkpoint is at `dir` or at `dir.old`.
fn replace(dir: &Path, staging: &Path) -> Result<(), CheckpointError> {
    let old = dir.with_extension("old");
    if dir.exists() {
        if old.exists() {
            fs::remove_dir_all(&old).map_err(io("cannot clear", &old))?;
        }
        fs::rename(dir, &old).map_err(io("cannot move aside", dir))?;
    }
    fs::rename(staging, dir).map_err(io("cannot move into place", dir))?;
    if old.exists() {
        fs::remove_dir_all(&old).map_err(io("cannot remove", &old))?;
    }
    Ok(())
}

/// The folder a checkpoint is read from: `dir`, or `dir.old` when a save
/// stopped between its two renames left the previous checkpoint there.
fn readable(dir: &Path) -> PathBuf {
    let old = dir.with_extension("old");
    if !dir.exists() && old.join(STATE).exists() {
        old
    } else {
        dir.to_owned()
    }
}

/// A checkpoint's `state.json`, without its weights.
pub fn read_state(dir: &Path) -> Result<CheckpointState, CheckpointError> {
    let path = readable(dir).join(STATE);
    let text = fs::read_to_string(&path).map_err(|source| CheckpointError::Io {
        what: "cannot read",
        path: path.clone(),
        source,
    })?;
    let invalid = |e: serde_json::Error| CheckpointError::Invalid { path: path.clone(), reason: e.to_string() };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(invalid)?;
    let mut state = CheckpointState::deserialize(&value).map_err(invalid)?;
    state.rules = rules_of_state(&value).map_err(invalid)?;
    Ok(state)
}

/// Starts `agent` from the trained checkpoint in `dir`: each online weight
/// with the same name and shape there is copied, and the target network set
/// to the online one; the optimiser and the counters start afresh. From a
/// DDQN-HVAC checkpoint on the same state and network sizes, a BDQ agent
/// gets the trunk, the value head and the HVAC branch (branch 0 in both),
/// and its other branches keep their initial weights. Returns the names of
/// those left as initialised. The caller checks that the layouts agree.
pub fn warm_start(agent: &mut Agent, dir: &Path) -> Result<Vec<String>, CheckpointError> {
    let path = readable(dir).join(ONLINE);
    let (online, _, _) = agent.stores_mut();
    let mut untouched = online.load_partial(&path).map_err(|source| CheckpointError::Torch { path, source })?;
    agent.sync_target();
    untouched.sort();
    Ok(untouched)
}

/// Reads a checkpoint back into a new agent, replay buffer included when
/// saved. A save stopped between its two renames left the previous
/// checkpoint at `dir.old`: that one is read then.
pub fn load(dir: &Path) -> Result<(Agent, CheckpointState), CheckpointError> {
    let state = read_state(dir)?;
    let dir = readable(dir);
    let dir = dir.as_path();
    let mut agent = Agent::new(state.state_size, &state.branch_sizes, state.exploration, state.hyperparameters.clone())
        .map_err(|source| CheckpointError::Torch { path: dir.to_owned(), source })?;
    let (online, target, adam) = agent.stores_mut();
    for (store, file) in [(online, ONLINE), (target, TARGET), (adam, ADAM)] {
        let path = dir.join(file);
        if file == ADAM && !path.exists() {
            // An older checkpoint: the optimiser starts afresh.
            continue;
        }
        store.load(&path).map_err(|source| CheckpointError::Torch { path: path.clone(), source })?;
    }
    agent.freeze(&state.frozen).map_err(|source| CheckpointError::Torch { path: dir.to_owned(), source })?;
    agent.env_steps = state.env_steps;
    agent.learn_steps = state.learn_steps;
    agent.set_optimizer_steps(state.optimizer_steps);
    let path = dir.join(REPLAY);
    if path.exists() {
        let text = fs::read_to_string(&path).map_err(|source| CheckpointError::Io {
            what: "cannot read",
            path: path.clone(),
            source,
        })?;
        for (line, row) in text.lines().enumerate() {
            let transition: Transition = serde_json::from_str(row).map_err(|e| CheckpointError::Invalid {
                path: path.clone(),
                reason: format!("line {}: {e}", line + 1),
            })?;
            agent.replay.push(transition);
        }
        let sampling = dir.join(SAMPLING);
        // Checkpoints written before the sampling state was kept resume at
        // one priority for all, as they always did.
        if sampling.exists() {
            let invalid = |reason: String| CheckpointError::Invalid { path: sampling.clone(), reason };
            let text = fs::read_to_string(&sampling).map_err(io("cannot read", &sampling))?;
            let file: SamplingFile = serde_json::from_str(&text).map_err(|e| invalid(e.to_string()))?;
            let tree = dir.join(TREE);
            let bytes = fs::read(&tree).map_err(io("cannot read", &tree))?;
            if bytes.len() % 8 != 0 {
                return Err(invalid(format!("{} is {} bytes, not a whole number of f64", TREE, bytes.len())));
            }
            let nodes = bytes.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
            let restored = octopus_replay::SamplingState { next: file.next, max_priority: file.max_priority, nodes };
            agent.replay.restore_sampling(restored).map_err(|e| invalid(e.to_string()))?;
        }
    }
    Ok((agent, state))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Hyperparameters {
        Hyperparameters {
            trunk: [16, 8],
            branch_hidden: 8,
            batch_size: 4,
            learning_starts: 4,
            ..Hyperparameters::default()
        }
    }

    /// A checkpoint state for `agent` (3 state values, branches of 5 and 4).
    fn small_state(agent: &Agent) -> CheckpointState {
        CheckpointState {
            kind: "bdq".into(),
            hyperparameters: agent.hp.clone(),
            exploration: agent.exploration,
            state_size: 3,
            branch_sizes: vec![5, 4],
            branches: vec!["hvac".into(), "lighting".into()],
            levels: paper_levels(),
            window_range: paper_window_range(),
            history: 0,
            state_items: vec!["outdoor_temperature".into(), "hour_sin".into(), "hour_cos".into()],
            rules: Rules::new(true, None, None, None).unwrap(),
            env_steps: agent.env_steps,
            learn_steps: agent.learn_steps,
            episodes: 0,
            optimizer_steps: agent.optimizer_steps(),
            warm_started_from: None,
            frozen: Vec::new(),
        }
    }

    #[test]
    fn greedy_actions_and_counters_survive_a_round_trip() {
        let mut agent = Agent::new(3, &[5, 4], Exploration::Gaussian, small()).unwrap();
        for i in 0..12 {
            agent.observe(Transition {
                state: vec![i as f32 / 12.0, 0.5, 0.1],
                actions: vec![i % 5, i % 4],
                reward: -(i as f32) / 10.0,
                next_state: vec![0.3, 0.2, 0.1],
                terminated: false,
                horizon: 1,
            });
        }
        let probes: Vec<Vec<f32>> = (0..8).map(|i| vec![i as f32 / 8.0, 1.0 - i as f32 / 8.0, 0.5]).collect();
        let before: Vec<Vec<usize>> = probes.iter().map(|p| agent.greedy(p)).collect();
        let q_before = agent.q_values(&probes[3]);
        let state = CheckpointState { episodes: 2, ..small_state(&agent) };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("checkpoint");
        save(&path, &mut agent, &state, true).unwrap();
        // A second save replaces the first whole.
        save(&path, &mut agent, &state, true).unwrap();
        assert!(!path.with_extension("partial").exists() && !path.with_extension("old").exists());

        let (loaded, loaded_state) = load(&path).unwrap();
        assert_eq!(loaded_state, state);
        assert_eq!((loaded.env_steps, loaded.learn_steps), (12, 9));
        assert_eq!(loaded.replay.len(), 12);
        let after: Vec<Vec<usize>> = probes.iter().map(|p| loaded.greedy(p)).collect();
        assert_eq!(after, before);
        assert_eq!(loaded.q_values(&probes[3]), q_before);
        assert_eq!(loaded.optimizer_steps(), 9);
        let mut loaded = loaded;
        let moments = |agent: &mut Agent| {
            let (_, _, adam) = agent.stores_mut();
            let mut all: Vec<(String, Vec<f32>)> = adam
                .variables()
                .into_iter()
                .map(|(name, t)| (name, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()))
                .collect();
            all.sort_by(|a, b| a.0.cmp(&b.0));
            all
        };
        let saved_moments = moments(&mut agent);
        assert!(saved_moments.iter().any(|(_, m)| m.iter().any(|x| *x != 0.0)), "Adam has moved");
        assert_eq!(moments(&mut loaded), saved_moments, "Adam's moments survive the round trip");
    }

    /// Guards resumes: every stored transition comes back in its slot, and
    /// so do the priorities, the sum-tree's sums and the next slot to
    /// overwrite, after the buffer has wrapped around (a resumed run
    /// samples and overwrites as the saved one would have).
    #[test]
    fn the_replay_buffer_comes_back_slot_by_slot_with_its_priorities_after_wrapping() {
        let hp = Hyperparameters { buffer_capacity: 5, learning_starts: 1_000, ..small() };
        let mut agent = Agent::new(3, &[5, 4], Exploration::Gaussian, hp.clone()).unwrap();
        for i in 0..8i64 {
            agent.store(Transition {
                state: vec![i as f32, 0.5, 0.1],
                actions: vec![i % 5, i % 4],
                reward: -(i as f32) / 10.0,
                next_state: vec![i as f32 + 0.5, 0.2, 0.1],
                terminated: i == 6,
                horizon: 1 + (i % 3) as u32,
            });
        }
        agent.replay.update(&[0, 3, 4], &[0.25, 3.0, 1.5]).unwrap();
        let state = CheckpointState { hyperparameters: hp, episodes: 1, ..small_state(&agent) };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("checkpoint");
        save(&path, &mut agent, &state, true).unwrap();
        let (loaded, _) = load(&path).unwrap();
        let slots = |agent: &Agent| agent.replay.slots().iter().collect::<Vec<_>>();
        assert_eq!(slots(&loaded), slots(&agent), "every transition in its slot");
        assert_eq!(slots(&loaded)[0].state[0], 5.0, "slot 0 holds the sixth transition: the buffer wrapped");
        let (saved, restored) = (agent.replay.sampling_state(), loaded.replay.sampling_state());
        assert_eq!(restored.next, 3, "the oldest, slot 3, is overwritten next");
        assert_eq!(restored, saved, "priorities, sums and the next slot");
    }

    #[test]
    fn a_warm_start_from_a_one_branch_agent_takes_its_trunk_value_and_first_branch() {
        let mut ddqn = Agent::new(3, &[5], Exploration::EpsilonGreedy, small()).unwrap();
        for i in 0..12 {
            ddqn.observe(Transition {
                state: vec![i as f32 / 12.0, 0.5, 0.1],
                actions: vec![i % 5],
                reward: -(i as f32) / 10.0,
                next_state: vec![0.3, 0.2, 0.1],
                terminated: false,
                horizon: 1,
            });
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ddqn");
        let state = CheckpointState {
            kind: "ddqn-hvac".into(),
            hyperparameters: small(),
            exploration: Exploration::EpsilonGreedy,
            state_size: 3,
            branch_sizes: vec![5],
            branches: vec!["hvac".into()],
            levels: paper_levels(),
            window_range: paper_window_range(),
            history: 0,
            state_items: vec!["outdoor_temperature".into()],
            rules: Rules::new(true, None, None, None).unwrap(),
            env_steps: ddqn.env_steps,
            learn_steps: ddqn.learn_steps,
            episodes: 1,
            optimizer_steps: ddqn.optimizer_steps(),
            warm_started_from: None,
            frozen: Vec::new(),
        };
        save(&path, &mut ddqn, &state, false).unwrap();

        let mut bdq = Agent::new(3, &[5, 4], Exploration::EpsilonGreedy, small()).unwrap();
        let probe = [0.25, 0.5, 0.75];
        let weights = |agent: &Agent, name: &str| {
            Vec::<f32>::try_from(agent.online_store().variables()[name].flatten(0, -1)).unwrap()
        };
        let lighting_before = weights(&bdq, "branch1_out.weight");
        assert_ne!(bdq.q_values(&probe)[0], ddqn.q_values(&probe)[0], "different initial weights");
        let untouched = warm_start(&mut bdq, &path).unwrap();
        assert_eq!(
            untouched,
            ["branch1_hidden.bias", "branch1_hidden.weight", "branch1_out.bias", "branch1_out.weight"]
        );
        // Q_0 = V + A_0 − mean A_0: the DDQN's own values.
        assert_eq!(bdq.q_values(&probe)[0], ddqn.q_values(&probe)[0]);
        assert_eq!(weights(&bdq, "branch1_out.weight"), lighting_before);
        assert_eq!(weights(&bdq, "trunk1.weight"), weights(&ddqn, "trunk1.weight"));
        assert_eq!((bdq.env_steps, bdq.learn_steps, bdq.optimizer_steps()), (0, 0, 0));
        assert_eq!(read_state(&path).unwrap(), state);
    }

    #[test]
    fn a_full_disk_while_saving_leaves_the_previous_checkpoint_whole() {
        let mut agent = Agent::new(3, &[5, 4], Exploration::Gaussian, small()).unwrap();
        let state = |episodes| CheckpointState {
            kind: "bdq".into(),
            hyperparameters: small(),
            exploration: Exploration::Gaussian,
            state_size: 3,
            branch_sizes: vec![5, 4],
            branches: vec!["hvac".into(), "lighting".into()],
            levels: paper_levels(),
            window_range: paper_window_range(),
            history: 0,
            state_items: vec!["outdoor_temperature".into()],
            rules: Rules::none(),
            env_steps: 0,
            learn_steps: 0,
            episodes,
            optimizer_steps: 0,
            warm_started_from: None,
            frozen: Vec::new(),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("checkpoint");
        save(&path, &mut agent, &state(5), true).unwrap();
        let probe = [0.2, 0.4, 0.6];
        let saved = agent.advantages(&probe);
        // New weights before the failing saves, so that a save that put any
        // of them in place would show.
        tch::no_grad(|| {
            for (_, mut variable) in agent.stores_mut().0.variables() {
                let _ = variable.f_add_scalar_(0.25).expect("an in-place add");
            }
        });
        assert_ne!(agent.advantages(&probe), saved, "the weights changed");
        // The next save's disk fills up half-way, on each of its JSON files.
        for full in [STATE, REPLAY] {
            let disk_full = |file: &Path, bytes: &[u8]| {
                if file.ends_with(full) {
                    Err(io::Error::new(io::ErrorKind::StorageFull, "No space left on device"))
                } else {
                    write_synced(file, bytes)
                }
            };
            let error = save_with(&path, &mut agent, &state(10), true, disk_full).unwrap_err().to_string();
            assert!(error.starts_with("cannot write") && error.contains(full), "{error}");
            let (loaded, loaded_state) = load(&path).unwrap();
            assert_eq!(loaded_state.episodes, 5, "the previous checkpoint is the one in place");
            assert_eq!(loaded.advantages(&probe), saved, "the previous checkpoint's weights");
            assert!(!path.with_extension("partial").exists(), "nothing half-written is left");
        }
        // A save stopped between its renames left the previous one aside.
        std::fs::rename(&path, path.with_extension("old")).unwrap();
        assert_eq!(load(&path).unwrap().1.episodes, 5);
    }

    #[test]
    fn a_state_written_before_the_rules_were_one_value_reads_its_flat_keys_as_the_rules() {
        // The shipped Merced BDQ's state.json, committed before, names its rules flat.
        let dir =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../energyplus_models/octopus_office/agents/merced/bdq");
        let text = fs::read_to_string(dir.join(STATE)).unwrap();
        assert!(text.contains("\"window_lockout_prevailing_c\": 15.0") && !text.contains("\"rules\""));
        let lockout = octopus_building::WindowLockout {
            min_outdoor_c: 15.0,
            heating_margin_k: None,
            contact_heating_c: Some(15.0),
            prevailing_min_c: Some(15.0),
        };
        let expected = Rules::new(true, Some(lockout), Some(16.67), Some(530.0)).unwrap();
        let state = read_state(&dir).unwrap();
        assert_eq!(state.rules, expected);
        // Written again, the state holds them nested, and reads back the same.
        let written = serde_json::to_value(&state).unwrap();
        assert!(written.get("window_lockout_c").is_none() && written["rules"]["window"]["prevailing_c"] == 15.0);
        assert_eq!(rules_of_state(&written).unwrap(), expected);
    }

    #[test]
    fn a_folder_without_a_checkpoint_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let error = load(dir.path()).unwrap_err().to_string();
        assert!(error.starts_with("cannot read") && error.contains("state.json"), "{error}");
    }
}
