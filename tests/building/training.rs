//! The agents against the real EnergyPlus: a tiny training run of each,
//! greedy evaluation from the checkpoint, and a killed run resumed with its
//! counters intact. These fail, never skip, when EnergyPlus is missing.

use std::path::{Path, PathBuf};
use std::time::Duration;

use octopus_agents::train::{self, TrainRequest};
use octopus_agents::{self as agent, Kind};
use octopus_bdq::checkpoint;
use octopus_building_tests::repo_root;
use octopus_env::config::{load_model, ConfigFile, ControllerEntry};
use octopus_env::config::{Rules, TrainingEntry, TransportChoice};
use octopus_env::{simulate, Simulation};

/// A network small enough for CI, learning from the first steps, on one
/// January day per episode.
fn tiny() -> ConfigFile {
    ConfigFile {
        agent: Some(
            toml::Table::try_from(octopus_bdq::Hyperparameters {
                trunk: [32, 16],
                branch_hidden: 16,
                batch_size: 16,
                learning_starts: 16,
                ..Default::default()
            })
            .expect("hyperparameters are a TOML table"),
        ),
        training: TrainingEntry { periods: vec!["1/9-1/9".into()], checkpoint_every: 1, ..TrainingEntry::default() },
        ..ConfigFile::default()
    }
}

/// [`tiny`] as a configuration file in `dir`, for the `octopus-agents`
/// binary: the office, one January day per episode, and `training` added to
/// its `[training]`.
fn tiny_config_file(dir: &Path, training: &str) -> PathBuf {
    let mut file = toml::Table::new();
    let model = repo_root().join("energyplus_models/octopus_office/octopus_office.toml");
    file.insert("model".into(), model.display().to_string().into());
    file.insert("agent".into(), tiny().agent.unwrap().into());
    let training: toml::Table = toml::from_str(&format!("periods = [\"1/9-1/9\"]\n{training}")).unwrap();
    file.insert("training".into(), training.into());
    let config = dir.join("config.toml");
    std::fs::write(&config, toml::to_string(&file).unwrap()).unwrap();
    config
}

/// The window lockout at 15 °C with these conditions.
fn lockout(margin_k: Option<f64>, contact_c: Option<f64>, season_c: Option<f64>) -> octopus_building::WindowLockout {
    octopus_building::WindowLockout {
        min_outdoor_c: 15.0,
        heating_margin_k: margin_k,
        contact_heating_c: contact_c,
        prevailing_min_c: season_c,
    }
}

fn request(kind: Kind, episodes: u64, out: &Path, resume: bool) -> TrainRequest {
    TrainRequest {
        kind,
        config: tiny(),
        model: load_model(&repo_root().join("energyplus_models/octopus_office/octopus_office.toml")).unwrap(),
        episodes,
        out: out.to_owned(),
        resume,
        progress: false,
    }
}

/// A greedy run of the agent in `checkpoint` on the office, January 10,
/// through the same path as `octopus eval`.
async fn greedy_day(checkpoint: &Path, dir: &Path) -> octopus_env::Outcome<Box<dyn octopus_building::Policy>> {
    octopus_agents::register();
    simulate(
        Simulation {
            config: ConfigFile::default(),
            model: load_model(&repo_root().join("energyplus_models/octopus_office/octopus_office.toml")).unwrap(),
            weather: "chicago".into(),
            weather_variation: None,
            period: Some("1/10-1/10".into()),
            dir: dir.to_owned(),
            energyplus: None,
            record: None,
            connect_timeout_s: None,
            read_timeout_s: None,
        },
        ControllerEntry::agent(checkpoint.to_owned()),
    )
    .await
    .expect("greedy evaluation runs")
}

/// The greedy day of `checkpoint` with its agent rules taken out of its
/// state (`rules`: the state's fields, set to `null` or `false`): the
/// control run that shows what a rule test's assertion would see without
/// the rule.
async fn greedy_day_without(
    checkpoint: &Path,
    rules: &[&str],
    dir: &Path,
) -> octopus_env::Outcome<Box<dyn octopus_building::Policy>> {
    let copy = dir.join("checkpoint-without-rules");
    std::fs::create_dir_all(&copy).unwrap();
    for entry in std::fs::read_dir(checkpoint).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), copy.join(entry.file_name())).unwrap();
    }
    let path = copy.join("state.json");
    let mut state: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let held = state["rules"].as_object_mut().expect("state.json holds its rules");
    for rule in rules {
        held.remove(*rule).unwrap_or_else(|| panic!("state.json's rules have no {rule}"));
    }
    std::fs::write(&path, state.to_string()).unwrap();
    greedy_day(&copy, &dir.join("eval")).await
}

fn csv_episodes(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    text.lines().skip(1).map(|l| l.split(',').next().unwrap().to_owned()).collect()
}

#[tokio::test]
async fn two_short_episodes_of_each_agent_train_and_evaluate() {
    let scratch = tempfile::tempdir().unwrap();
    for kind in [Kind::Bdq, Kind::DdqnHvac] {
        let out = scratch.path().join(kind.name());
        let trained = train::train(request(kind, 2, &out, false)).await.expect("training runs");
        assert_eq!(trained.episodes, 2);
        assert_eq!(trained.env_steps, 2 * 96);
        assert!(trained.learn_steps > 0);
        assert_eq!(csv_episodes(&out), ["0", "1"]);
        let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
        assert_eq!((state.kind.as_str(), state.episodes), (kind.name(), 2));
        let expected_branches: &[usize] = if kind == Kind::Bdq { &[66, 33, 33, 33] } else { &[66] };
        assert_eq!(state.branch_sizes, expected_branches);

        let outcome = greedy_day(&out.join("checkpoint"), &scratch.path().join(format!("{}-eval", kind.name()))).await;
        assert_eq!(outcome.controller.summary().steps, 96);
        // The evaluation acted as the saved agent's greedy policy does: the
        // same states (from the second recorded step on, when the history
        // frame is recorded too) give the same actions.
        let model = load_model(&repo_root().join("energyplus_models/octopus_office/octopus_office.toml")).unwrap();
        let (mut greedy, _) = agent::greedy_policy(&out.join("checkpoint"), &model).unwrap();
        let roles = &outcome.controller.setup().roles;
        let records = outcome.controller.records();
        let mut compared = 0;
        for (k, pair) in records.windows(2).enumerate() {
            let context = octopus_building::Context {
                time: pair[0].time,
                clock: pair[0].clock,
                observation: octopus_building::Observation::new(roles, &pair[0].outputs),
                reward: Some(pair[0].terms),
                measures: Some(pair[0].measures),
            };
            let actuation = octopus_building::Policy::act(&mut greedy, &context).unwrap();
            if k == 0 {
                continue;
            }
            let chosen: Vec<f64> = roles.actuators.iter().map(|a| actuation.get(a.role).unwrap()).collect();
            assert_eq!(chosen, pair[1].applied, "{}: step {k}", kind.name());
            compared += 1;
        }
        assert_eq!(compared, 94);
    }
}

/// The lighting branch's slice of an agent's advantages (branch 1, after
/// the HVAC branch's).
fn lighting_advantages(agent: &octopus_bdq::Agent, state: &[f32]) -> Vec<f32> {
    let (hvac, lighting) = (agent.branch_sizes[0] as usize, agent.branch_sizes[1] as usize);
    agent.advantages(state)[hvac..hvac + lighting].to_vec()
}

/// An ensemble of two agents trained alike but with other seeds acts, at
/// every step of a day, on the argmax of its members' mean Q-values per
/// branch, computed here from each member's own values; and somewhere its
/// choice is not its first member's alone.
#[tokio::test]
async fn an_ensemble_of_two_different_agents_acts_on_their_mean_q_values() {
    let scratch = tempfile::tempdir().unwrap();
    let mut members = Vec::new();
    for seed in [1, 2] {
        let out = scratch.path().join(format!("seed{seed}"));
        let mut request = request(Kind::Bdq, 1, &out, false);
        request.config.agent.as_mut().unwrap().insert("seed".into(), seed.into());
        train::train(request).await.expect("training runs");
        members.push(out.join("checkpoint"));
    }
    let ensemble = scratch.path().join("ensemble");
    std::fs::create_dir_all(&ensemble).unwrap();
    let names: Vec<String> = members.iter().map(|m| format!("{:?}", m.display().to_string())).collect();
    std::fs::write(ensemble.join("ensemble.toml"), format!("members = [{}]\n", names.join(", "))).unwrap();
    let loaded: Vec<octopus_bdq::Agent> = members.iter().map(|m| checkpoint::load(m).unwrap().0).collect();

    let model = load_model(&repo_root().join("energyplus_models/octopus_office/octopus_office.toml")).unwrap();
    let (mut policy, name) = agent::greedy_policy(&ensemble, &model).unwrap();
    assert_eq!(name, "bdq ensemble of 2");
    let outcome = greedy_day(&members[0], &scratch.path().join("day")).await;
    let roles = &outcome.controller.setup().roles;
    let (mut steps, mut unlike_first) = (0, 0);
    for record in outcome.controller.records() {
        let context = octopus_building::Context {
            time: record.time,
            clock: record.clock,
            observation: octopus_building::Observation::new(roles, &record.outputs),
            reward: Some(record.terms),
            measures: Some(record.measures),
        };
        octopus_building::Policy::act(&mut policy, &context).unwrap();
        let (state, chosen) = policy.last_decision().expect("a decision");
        let q: Vec<Vec<Vec<f32>>> = loaded.iter().map(|agent| agent.q_values(state)).collect();
        let expected: Vec<usize> = (0..q[0].len())
            .map(|branch| {
                let mean: Vec<f32> =
                    (0..q[0][branch].len()).map(|a| q.iter().map(|m| m[branch][a]).sum::<f32>() / 2.0).collect();
                // The first of the largest, as the agents' own argmax.
                (0..mean.len()).fold(0, |best, a| if mean[a] > mean[best] { a } else { best })
            })
            .collect();
        assert_eq!(chosen, expected.as_slice(), "at {}", record.clock);
        if chosen != loaded[0].greedy(state).as_slice() {
            unlike_first += 1;
        }
        steps += 1;
    }
    assert_eq!(steps, 96);
    assert!(unlike_first > 0, "the second member changes some choice of the first");
}

#[tokio::test]
async fn a_bdq_agent_warm_started_from_ddqn_hvac_begins_with_its_setpoint_values() {
    let scratch = tempfile::tempdir().unwrap();
    let ddqn = scratch.path().join("ddqn");
    train::train(request(Kind::DdqnHvac, 1, &ddqn, false)).await.expect("DDQN-HVAC trains");
    let from = ddqn.join("checkpoint");

    let bdq = scratch.path().join("bdq");
    let mut warm = request(Kind::Bdq, 1, &bdq, false);
    warm.config.training.warm_start = Some(from.clone());
    // No update in this episode, so that the saved weights are the start's.
    warm.config.agent.as_mut().unwrap().insert("learning_starts".into(), 1_000_000.into());
    train::train(warm).await.expect("the warm-started BDQ trains");
    let (ddqn_agent, _) = checkpoint::load(&from).unwrap();
    let (bdq_agent, state) = checkpoint::load(&bdq.join("checkpoint")).unwrap();
    assert_eq!(bdq_agent.learn_steps, 0);
    let provenance = state.warm_started_from.expect("the checkpoint says where it started");
    assert!(provenance.starts_with("ddqn-hvac of 1 episodes in") && provenance.ends_with("checkpoint"), "{provenance}");
    // Equal to rounding: libtorch may sum a layer in another order from one
    // run to the next (a busy machine gets other kernels), which moved one
    // value's last digit (-0.04024607 against -0.040246066) in a run beside
    // four trainings.
    for probe in [vec![0.0; state.state_size], vec![0.5; state.state_size], vec![-1.0; state.state_size]] {
        let (ours, theirs) = (&bdq_agent.q_values(&probe)[0], &ddqn_agent.q_values(&probe)[0]);
        assert_eq!(ours.len(), theirs.len());
        assert!(ours.iter().zip(theirs).all(|(a, b)| (a - b).abs() < 1e-6), "the HVAC branch is DDQN-HVAC's");
    }

    // Frozen, the trunk and HVAC branch stay DDQN-HVAC's (its setpoint
    // choices, the Q level shifted by the value head) while the rest learns.
    let frozen = scratch.path().join("frozen");
    let mut warm = request(Kind::Bdq, 1, &frozen, false);
    warm.config.training.warm_start = Some(from.clone());
    warm.config.training.warm_start_frozen = true;
    train::train(warm).await.expect("the frozen warm start trains");
    let (frozen_agent, state) = checkpoint::load(&frozen.join("checkpoint")).unwrap();
    assert!(frozen_agent.learn_steps > 0);
    assert!(
        state.frozen.contains(&"trunk1.weight".to_owned()) && state.frozen.contains(&"branch0_out.bias".to_owned())
    );
    assert!(
        !state.frozen.iter().any(|name| name.starts_with("branch1") || name.starts_with("value_")),
        "{:?}",
        state.frozen
    );
    for probe in [vec![0.0; state.state_size], vec![0.5; state.state_size], vec![-1.0; state.state_size]] {
        let (ours, theirs) = (&frozen_agent.q_values(&probe)[0], &ddqn_agent.q_values(&probe)[0]);
        let shift = ours[0] - theirs[0];
        assert!(ours.iter().zip(theirs).all(|(a, b)| (a - b - shift).abs() < 1e-4), "the HVAC advantages did not move");
        assert_eq!(frozen_agent.greedy(&probe)[0], ddqn_agent.greedy(&probe)[0]);
        // The lighting branch's own advantages, not its Q-values: those
        // carry the value head, which learns whatever the branch does.
        assert_ne!(
            lighting_advantages(&frozen_agent, &probe),
            lighting_advantages(&bdq_agent, &probe),
            "the lighting branch learnt"
        );
    }

    // Another network shape cannot start from it, and says why.
    let mut misfit = request(Kind::Bdq, 1, &scratch.path().join("misfit"), false);
    misfit.config.training.warm_start = Some(from);
    misfit.config.agent.as_mut().unwrap().insert("trunk".into(), toml::Value::Array(vec![24.into(), 16.into()]));
    let error = format!("{:#}", train::train(misfit).await.expect_err("a different trunk is refused"));
    assert!(
        error.contains("warm_start") && error.contains("trunk [32, 16]") && error.contains("trunk [24, 16]"),
        "{error}"
    );
}

#[tokio::test]
async fn with_keep_checkpoints_every_checkpoint_stays_as_a_snapshot_without_the_replay() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    let mut keeping = request(Kind::Bdq, 2, &out, false);
    keeping.config.training.keep_checkpoints = true;
    keeping.config.training.save_replay = true;
    train::train(keeping).await.expect("training runs");
    for episodes in [1, 2] {
        let snapshot = out.join("snapshots").join(format!("episode-{episodes:04}"));
        let (_, state) = checkpoint::load(&snapshot).unwrap();
        assert_eq!(state.episodes, episodes);
        assert!(!snapshot.join("replay.jsonl").exists(), "a snapshot leaves the replay buffer out");
    }
    assert!(out.join("checkpoint").join("replay.jsonl").exists(), "the checkpoint keeps it, as asked");
    let weights = |dir: &Path| std::fs::read(dir.join("online.ot")).unwrap();
    assert_eq!(
        weights(&out.join("snapshots").join("episode-0002")),
        weights(&out.join("checkpoint")),
        "the last snapshot is the final checkpoint"
    );
}

#[tokio::test]
async fn the_learner_beside_energyplus_takes_the_same_updates_and_repeats_itself() {
    let scratch = tempfile::tempdir().unwrap();
    // A sync every 40 transitions: two and a bit per 96-step day, so that
    // the end of an episode falls inside a sync's day.
    let run = |name: &str, sync_steps: usize| {
        let out = scratch.path().join(name);
        let mut request = request(Kind::Bdq, 2, &out, false);
        request.config.training.learner_sync_steps = sync_steps;
        (out, request)
    };
    let mut trained = Vec::new();
    for (name, sync_steps) in [("in-turn", 0), ("beside", 40), ("beside-again", 40)] {
        let (out, request) = run(name, sync_steps);
        let counters = train::train(request).await.expect("training runs");
        let (agent, _) = checkpoint::load(&out.join("checkpoint")).unwrap();
        trained.push((out, counters, agent));
    }
    let [(in_turn_out, in_turn, in_turn_agent), (beside_out, beside, beside_agent), (again_out, _, again_agent)] =
        &trained[..]
    else {
        unreachable!()
    };
    assert_eq!(beside, in_turn, "the same transitions and updates, beside EnergyPlus or in turn");
    // Every column but the times: the second run is the first's, to the bit.
    let untimed = |out: &Path| -> Vec<Vec<String>> {
        let mut reader = csv::Reader::from_path(out.join("episodes.csv")).unwrap();
        let header = reader.headers().unwrap().clone();
        let timed = |i: usize| ["wall_s", "learner_s", "energyplus_s"].contains(&&header[i]);
        reader
            .records()
            .map(|row| {
                let row = row.unwrap();
                (0..row.len()).filter(|&i| !timed(i)).map(|i| row[i].to_owned()).collect()
            })
            .collect()
    };
    assert_eq!(untimed(again_out), untimed(beside_out));
    let probe = vec![0.3; beside_agent.state_size as usize];
    assert_eq!(again_agent.q_values(&probe), beside_agent.q_values(&probe), "the same weights");
    // Beside EnergyPlus the actor acts on weights one sync behind, so once
    // learning starts its episodes and weights are not the in-turn run's: a
    // run that ignored learner_sync_steps would repeat the in-turn run.
    assert_ne!(untimed(beside_out), untimed(in_turn_out), "the actor beside the learner acts a sync behind");
    assert_ne!(beside_agent.q_values(&probe), in_turn_agent.q_values(&probe));
}

/// `octopus-agents` beside this test's binary: the workspace's `cargo test`
/// builds it (scripts/test.sh).
fn octopus_agents() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let binary = exe.parent().and_then(Path::parent).unwrap().join("octopus-agents");
    assert!(binary.is_file(), "{} is missing: run the workspace's tests (scripts/test.sh)", binary.display());
    binary
}

/// A trainer process killed (SIGKILL) after it wrote an episode's row past
/// its last checkpoint: the resumed run drops that row, runs the episode
/// again, and leaves one row per episode, the saved ones as they were.
#[tokio::test]
async fn a_killed_training_run_resumes_from_its_checkpoint() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    // Checkpoints after the second and fourth episodes; episode folders
    // are kept, so that a re-run episode would show.
    let config = tiny_config_file(scratch.path(), "checkpoint_every = 2\nkeep_episode_output = true\n");
    let train = |resume: bool| {
        let mut command = std::process::Command::new(octopus_agents());
        command.args(["train", "--agent", "bdq", "--episodes", "4", "--quiet", "--config"]).arg(&config);
        command.arg(if resume { "--resume" } else { "--out" }).arg(&out);
        command
    };
    let mut trainer = train(false).stderr(std::process::Stdio::null()).spawn().expect("octopus-agents starts");
    let csv = out.join("episodes.csv");
    let mut waited = Duration::ZERO;
    while !std::fs::read_to_string(&csv).is_ok_and(|text| text.lines().count() >= 4) {
        assert!(waited < Duration::from_secs(120), "no third episode's row appeared");
        assert!(trainer.try_wait().unwrap().is_none(), "the trainer ended before it was killed");
        tokio::time::sleep(Duration::from_millis(10)).await;
        waited += Duration::from_millis(10);
    }
    trainer.kill().unwrap();
    trainer.wait().unwrap();
    let (_, saved) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!(saved.episodes, 2, "killed between the checkpoints of the second and fourth episodes");
    assert_eq!(csv_episodes(&out), ["0", "1", "2"], "the third episode's row, past the checkpoint, was written");
    let csv_before = std::fs::read_to_string(&csv).unwrap();
    let rows_before: Vec<&str> = csv_before.lines().take(3).collect();
    let finished = |episode: usize| {
        std::fs::metadata(out.join("episodes").join(format!("{episode:04}")).join("eplusout.err"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let finished_before: Vec<_> = (0..2).map(finished).collect();

    let resumed = train(true).output().expect("octopus-agents runs");
    assert!(resumed.status.success(), "the run resumes: {}", String::from_utf8_lossy(&resumed.stderr));
    assert_eq!(csv_episodes(&out), ["0", "1", "2", "3"], "one row per episode, none lost or doubled");
    let (_, done) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!((done.episodes, done.env_steps), (4, 4 * 96), "the step counter went on from the checkpoint");
    let csv_after = std::fs::read_to_string(&csv).unwrap();
    let rows_after: Vec<&str> = csv_after.lines().take(3).collect();
    assert_eq!(rows_after, rows_before, "the saved episodes' rows are byte for byte as they were");
    let finished_after: Vec<_> = (0..2).map(finished).collect();
    assert_eq!(finished_after, finished_before, "the saved episodes did not run again");

    let again = train::train(request(Kind::Bdq, 4, &out, false)).await;
    assert!(again.is_err(), "a new run refuses a folder that holds one");
}

/// A run stopped at a checkpoint and resumed trains as one that never
/// stopped, to the bit: the weights, Adam, the counters and the replay
/// buffer's sampling (its priorities, sum-tree and next slot) all come back.
/// The budget study's runs go on across machines this way. A buffer of 200
/// transitions is full after the second episode, so the last ones also
/// overwrite ring-wise from where the saved buffer would have.
#[tokio::test]
async fn a_resumed_run_trains_as_one_that_never_stopped() {
    let scratch = tempfile::tempdir().unwrap();
    let mut config = tiny();
    let mut agent = config.agent.take().unwrap();
    agent.insert("buffer_capacity".into(), 200.into());
    config.agent = Some(agent);
    config.training.checkpoint_every = 2;
    config.training.save_replay = true;
    let run = |out: PathBuf, episodes: u64, resume: bool| {
        let config = config.clone();
        async move {
            let request = TrainRequest { config, ..request(Kind::Bdq, episodes, &out, resume) };
            train::train(request).await.expect("training runs");
        }
    };
    let whole = scratch.path().join("whole");
    run(whole.clone(), 4, false).await;
    let parted = scratch.path().join("parted");
    run(parted.clone(), 2, false).await;
    run(parted.clone(), 4, true).await;
    let without_clocks = |out: &Path| -> Vec<Vec<String>> {
        let mut reader = csv::Reader::from_path(out.join("episodes.csv")).unwrap();
        let headers = reader.headers().unwrap().clone();
        let keep: Vec<usize> =
            (0..headers.len()).filter(|&i| !["wall_s", "learner_s", "energyplus_s"].contains(&&headers[i])).collect();
        reader.records().map(|r| keep.iter().map(|&i| r.as_ref().unwrap()[i].to_owned()).collect()).collect()
    };
    let (whole_rows, parted_rows) = (without_clocks(&whole), without_clocks(&parted));
    assert_eq!(whole_rows.len(), 4);
    for (episode, (a, b)) in whole_rows.iter().zip(&parted_rows).enumerate() {
        assert_eq!(a, b, "episode {episode}: the resumed run parted from the whole one");
    }
    let (whole_agent, _) = checkpoint::load(&whole.join("checkpoint")).unwrap();
    let (parted_agent, _) = checkpoint::load(&parted.join("checkpoint")).unwrap();
    assert_eq!(whole_agent.replay.len(), 200, "the buffer filled and wrapped");
    assert_eq!(whole_agent.replay.sampling_state(), parted_agent.replay.sampling_state());
}

#[tokio::test]
async fn the_chosen_state_and_each_episodes_weather_seed_are_recorded_and_checked() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("ddqn");
    let mut config = tiny();
    let extra = ["occupied", "hour_sin", "hour_cos", "weekday", "outdoor_temperature_next_hour"];
    config.training.state.extend(extra.map(String::from));
    train::train(TrainRequest { config, ..request(Kind::DdqnHvac, 2, &out, false) }).await.expect("training runs");
    let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!(state.state_items.len(), 20);
    assert_eq!(state.state_items[15..], extra);
    assert_eq!(state.state_size, 2 * 20, "history 1: two frames");
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("episode,weather,weather_seed,period,"));
    for (episode, line) in lines.enumerate() {
        // The label holds a comma: `"Chicago O'Hare TMY3, varied (seed N)"`.
        let after_label = line.splitn(3, '"').nth(2).unwrap();
        let seed = after_label.split(',').nth(1).unwrap();
        assert_eq!(seed, episode.to_string(), "{line}");
        assert!(line.contains(&format!("varied (seed {episode})")), "{line}");
    }
    assert!(!out.join("episodes").join("0000.epw").exists(), "a varied weather file is removed after its episode");

    // The checkpoint refuses a building without the sensors its state reads.
    let zone = load_model(&repo_root().join("energyplus_models/test_zone/test_zone.toml")).unwrap();
    let error = format!("{:#}", agent::greedy_policy(&out.join("checkpoint"), &zone).unwrap_err());
    assert!(error.contains("state item occupied needs the occupants sensor"), "{error}");
    // ...and a resume whose configuration asks for another state.
    let resumed = train::train(request(Kind::DdqnHvac, 3, &out, true)).await;
    let error = format!("{:#}", resumed.unwrap_err());
    assert!(error.contains("the configuration asks for [outdoor_temperature"), "{error}");
}

/// Kills the EnergyPlus of `dir` (its command line names the folder: the
/// spawned `energyplus`, or the API's worker) in the middle of a three-day
/// episode: once its time-step output (asked for with `keep_output`) has
/// grown to about half of the 94 kB the three days write. On a thread of
/// its own: a run through the API blocks the runtime's.
fn kill_energyplus_midway(dir: PathBuf) {
    let eso = dir.join("eplusout.eso");
    let mut waited = Duration::ZERO;
    while std::fs::metadata(&eso).map(|m| m.len()).unwrap_or(0) < 45_000 {
        assert!(waited < Duration::from_secs(60), "episode 0 never got going");
        std::thread::sleep(Duration::from_micros(500));
        waited += Duration::from_micros(500);
    }
    let status = std::process::Command::new("pkill").args(["-KILL", "-f", dir.to_str().unwrap()]).status().unwrap();
    assert!(status.success(), "pkill found the EnergyPlus of {}", dir.display());
}

/// Over both transports: the spawned `energyplus`, or the API's worker.
#[tokio::test]
async fn an_episode_whose_energyplus_is_killed_is_retried_and_training_goes_on() {
    for transport in [TransportChoice::Bcvtb, TransportChoice::Api] {
        an_episode_whose_energyplus_is_killed_is_retried(transport).await;
    }
}

async fn an_episode_whose_energyplus_is_killed_is_retried(transport: TransportChoice) {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("killed");
    let mut request = request(Kind::DdqnHvac, 2, &out, false);
    request.config.energyplus.transport = Some(transport);
    request.config.training.periods = vec!["1/9-1/11".into()];
    request.config.training.save_replay = true;
    // EnergyPlus's eplusout.eso is what shows how far the episode is.
    request.config.energyplus.keep_output = Some(true);
    let episode = out.join("episodes").join("0000");
    let killer = std::thread::spawn(move || kill_energyplus_midway(episode));
    let trained = train::train(request).await.expect("training goes on after the kill");
    killer.join().expect("EnergyPlus was killed mid-episode");
    assert_eq!(trained.episodes, 2);
    assert_eq!(csv_episodes(&out), ["0", "1"], "one row per finished episode");
    let partial = trained.env_steps - 2 * 3 * 96;
    assert!(partial > 0 && partial < 3 * 96, "the killed attempt's {partial} whole transitions are kept and counted");
    let (agent, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!(state.env_steps, trained.env_steps);
    assert_eq!(agent.replay.len() as u64, state.env_steps, "every counted transition is in the buffer, no other");
    assert!(!out.join("episodes").join("0000").exists(), "episode output is not kept by default");
}

/// Over both transports: a spawned EnergyPlus that exits, and an API
/// worker whose `energyplus()` returns its failure.
#[tokio::test]
async fn an_episode_that_fails_twice_ends_training_with_energypluss_fatal_line() {
    let scratch = tempfile::tempdir().unwrap();
    // A weather file EnergyPlus refuses: the first record's month is 13.
    let text =
        std::fs::read_to_string(repo_root().join("weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw")).unwrap();
    let broken = scratch.path().join("broken.epw");
    std::fs::write(&broken, text.replacen("\n1986,1,1,1,", "\n1986,13,1,1,", 1)).unwrap();
    for transport in [TransportChoice::Bcvtb, TransportChoice::Api] {
        let out = scratch.path().join(format!("fatal-{transport:?}"));
        let mut request = request(Kind::DdqnHvac, 2, &out, false);
        request.config.training.weathers = vec!["chicago".into(), broken.to_string_lossy().into_owned()];
        request.config.training.weather_variation.sigma = 0.0;
        request.config.energyplus.transport = Some(transport);
        let error = format!("{:#}", train::train(request).await.expect_err("episode 1 cannot run"));
        assert!(error.contains("episode 1 failed twice"), "{transport:?}: {error}");
        assert!(
            error.contains("**  Fatal  ** Program terminates") && error.contains("Invalid Date, Year=1986, Month=13"),
            "{transport:?}: {error}"
        );
        assert_eq!(csv_episodes(&out), ["0"], "{transport:?}: the finished episode's row stays");
        let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
        assert_eq!(state.episodes, 1, "{transport:?}: the last checkpoint stays");
    }
}

/// A crash inside EnergyPlus run through the API (an abort, injected at the
/// 50th exchange of every run) ends its worker, not the trainer: the
/// episode is retried, fails again, and training ends with the cause and
/// the checkpoint of the episode before whole; `--resume` goes on from it.
#[test]
fn an_abort_inside_energyplus_through_the_api_leaves_a_checkpoint_that_resumes() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    let config = tiny_config_file(scratch.path(), "checkpoint_every = 1\n");
    let train = |episodes: &str, resume: bool, fault: Option<&str>| {
        let mut command = std::process::Command::new(octopus_agents());
        command.args(["train", "--agent", "bdq", "--transport", "api", "--quiet", "--episodes", episodes]);
        command.arg("--config").arg(&config).arg(if resume { "--resume" } else { "--out" }).arg(&out);
        if let Some(fault) = fault {
            command.env("OCTOPUS_INJECT_FAULT", fault);
        }
        command.output().expect("octopus-agents runs")
    };
    let first = train("1", false, None);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));

    let crashed = train("3", true, Some("abort@50"));
    let said = String::from_utf8_lossy(&crashed.stderr);
    assert_eq!(crashed.status.code(), Some(1), "the trainer ends by itself: {said}");
    assert!(said.contains("episode 1 failed twice") && said.contains("the EnergyPlus worker died"), "{said}");
    assert!(said.contains("signal: 6 (SIGABRT)"), "{said}");
    let (_, saved) = checkpoint::load(&out.join("checkpoint")).expect("the checkpoint is whole");
    assert_eq!(saved.episodes, 1);
    assert_eq!(csv_episodes(&out), ["0"]);

    let resumed = train("3", true, None);
    assert!(resumed.status.success(), "the run resumes: {}", String::from_utf8_lossy(&resumed.stderr));
    assert_eq!(csv_episodes(&out), ["0", "1", "2"], "one row per episode, none lost or doubled");
    let (_, done) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!((done.episodes, done.env_steps), (3, 3 * 96));
}

#[tokio::test]
async fn with_the_scheduled_shutoff_the_agents_lights_are_off_outside_office_hours() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    let mut request = request(Kind::Bdq, 1, &out, false);
    request.config.training.rules = Rules::new(true, None, None, None).unwrap();
    train::train(request).await.expect("training runs");
    let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert!(state.rules.lights_shutoff(), "the checkpoint records the rule");

    let outcome = greedy_day(&out.join("checkpoint"), &scratch.path().join("eval")).await;
    let dimming = outcome.controller.setup().roles.actuator_index(octopus_building::Actuator::Dimming).unwrap();
    let office_hours = octopus_building::OfficeHours::default();
    let records = outcome.controller.records();
    // A record's inputs were chosen at the start of its step, a step earlier.
    let outside: Vec<f64> = records
        .iter()
        .filter(|r| !office_hours.contains(r.clock - chrono::Duration::minutes(15)))
        .map(|r| r.applied[dimming])
        .collect();
    assert_eq!(outside.len(), 96 - 40);
    assert!(outside.iter().all(|&d| d == 0.0), "{outside:?}");

    // The same agent without the rule leaves some light on out of hours.
    let control =
        greedy_day_without(&out.join("checkpoint"), &["lights_shutoff"], &scratch.path().join("control")).await;
    let lit = control
        .controller
        .records()
        .iter()
        .filter(|r| !office_hours.contains(r.clock - chrono::Duration::minutes(15)) && r.applied[dimming] > 0.0)
        .count();
    assert!(lit > 0, "without the shutoff the agent's lights are on out of hours somewhere");
}

#[tokio::test]
async fn with_the_window_lockout_the_agent_keeps_the_window_closed_in_a_chicago_january() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    let mut locked = request(Kind::Bdq, 1, &out, false);
    locked.config.training.rules = Rules::new(false, Some(lockout(None, None, None)), None, None).unwrap();
    train::train(locked).await.expect("training runs");
    let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!(state.rules.window().map(|w| w.min_outdoor_c), Some(15.0), "the checkpoint records the rule");

    // Chicago's 10 January stays far below 15 °C: the lockout holds all day.
    let outcome = greedy_day(&out.join("checkpoint"), &scratch.path().join("eval")).await;
    let window = outcome.controller.setup().roles.actuator_index(octopus_building::Actuator::WindowOpening).unwrap();
    let openings: Vec<f64> = outcome.controller.records().iter().map(|r| r.applied[window]).collect();
    assert_eq!(openings.len(), 96);
    assert!(openings.iter().all(|&w| w == 0.0), "{openings:?}");
    let control = greedy_day_without(&out.join("checkpoint"), &["window"], &scratch.path().join("control")).await;
    let opened = control.controller.records().iter().filter(|r| r.applied[window] > 0.0).count();
    assert!(opened > 0, "without the lockout the agent opens the window somewhere");

    let mut resumed = request(Kind::Bdq, 2, &out, true);
    resumed.config.training.rules = Rules::none();
    let error = format!("{:#}", train::train(resumed).await.unwrap_err());
    assert!(error.contains("window.lockout_c = 15; the configuration asks for none"), "{error}");
}

#[tokio::test]
async fn with_the_heating_setback_the_agents_heating_setpoint_is_capped_outside_the_hvac_hours_only() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("ddqn-hvac");
    let mut capped = request(Kind::DdqnHvac, 1, &out, false);
    capped.config.training.rules = Rules::new(false, None, Some(16.67), None).unwrap();
    train::train(capped).await.expect("training runs");
    let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!(state.rules.heating_setback().map(|s| s.cap_c), Some(16.67), "the checkpoint records the rule");

    // 10 January 2017 was a Tuesday: the HVAC hours are 5:00-18:00.
    let outcome = greedy_day(&out.join("checkpoint"), &scratch.path().join("eval")).await;
    let heating = outcome.controller.setup().roles.actuator_index(octopus_building::Actuator::HeatingSetpoint).unwrap();
    let hvac_hours = octopus_building::HeatingSetback::with_cap(16.67).hvac_hours;
    // A record's inputs were chosen at the start of its step, a step earlier.
    let (within, outside): (Vec<_>, Vec<_>) = outcome
        .controller
        .records()
        .iter()
        .map(|r| (hvac_hours.contains(r.clock - chrono::Duration::minutes(15)), r.applied[heating]))
        .partition(|(within, _)| *within);
    assert_eq!((within.len(), outside.len()), (52, 44));
    assert!(outside.iter().all(|&(_, setpoint)| setpoint <= 16.67), "{outside:?}");
    // Within the HVAC hours the agent's own setpoints stand, above the cap.
    assert!(within.iter().any(|&(_, setpoint)| setpoint > 16.67), "{within:?}");
    let control =
        greedy_day_without(&out.join("checkpoint"), &["heating_setback_c"], &scratch.path().join("control")).await;
    let above = control
        .controller
        .records()
        .iter()
        .filter(|r| !hvac_hours.contains(r.clock - chrono::Duration::minutes(15)) && r.applied[heating] > 16.67)
        .count();
    assert!(above > 0, "without the setback the agent heats above the cap out of hours somewhere");

    let mut resumed = request(Kind::DdqnHvac, 2, &out, true);
    resumed.config.training.rules = Rules::none();
    let error = format!("{:#}", train::train(resumed).await.unwrap_err());
    assert!(error.contains("heating_setback_c = 16.67; the configuration asks for none"), "{error}");
}

#[tokio::test]
async fn with_the_daylight_floor_the_agents_lights_never_dim_below_what_the_daylight_leaves_to_520_lux() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    let mut floored = request(Kind::Bdq, 1, &out, false);
    let every = Rules::new(false, Some(lockout(Some(1.0), Some(15.0), Some(15.0))), None, Some(520.0)).unwrap();
    floored.config.training.rules = every.clone();
    train::train(floored).await.expect("training runs");
    let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert_eq!(state.rules, every, "the checkpoint records the rules");

    // Each decision sees the daylight of the step before it.
    let outcome = greedy_day(&out.join("checkpoint"), &scratch.path().join("eval")).await;
    let roles = &outcome.controller.setup().roles;
    let dimming = roles.actuator_index(octopus_building::Actuator::Dimming).unwrap();
    let daylight = roles.sensor_index(octopus_building::Sensor::DaylightIlluminance).unwrap();
    let floor = octopus_building::DaylightDimming { target_lux: 520.0, design_lux: 500.0 };
    let records = outcome.controller.records();
    let mut office_steps = 0;
    for pair in records.windows(2) {
        if octopus_building::OfficeHours::default().contains(pair[0].clock) {
            office_steps += 1;
            let level = floor.level(Some(pair[0].outputs[daylight]));
            assert!(
                pair[1].applied[dimming] >= level - 1e-9,
                "at {}: {} below {level}",
                pair[1].clock,
                pair[1].applied[dimming]
            );
        }
    }
    assert_eq!(office_steps, 40, "10 January 2017 was a Tuesday: 8:00-18:00");
    let control =
        greedy_day_without(&out.join("checkpoint"), &["daylight_floor_lux"], &scratch.path().join("control")).await;
    let below = control
        .controller
        .records()
        .windows(2)
        .filter(|pair| {
            octopus_building::OfficeHours::default().contains(pair[0].clock)
                && pair[1].applied[dimming] < floor.level(Some(pair[0].outputs[daylight])) - 1e-9
        })
        .count();
    assert!(below > 0, "without the floor the agent dims below it somewhere");

    // A resume that leaves out the floor, the contact or the heating season is refused.
    for (contact, season, floor, says) in [
        (Some(15.0), Some(15.0), None, "daylight_floor_lux = 520"),
        (None, Some(15.0), Some(520.0), "window.contact_heating_c = 15"),
        (Some(15.0), None, Some(520.0), "window.prevailing_c = 15"),
    ] {
        let mut resumed = request(Kind::Bdq, 2, &out, true);
        resumed.config.training.rules =
            Rules::new(false, Some(lockout(Some(1.0), contact, season)), None, floor).unwrap();
        let error = format!("{:#}", train::train(resumed).await.unwrap_err());
        assert!(error.contains(says), "{error}");
    }
}

/// The flat keys of a `[training]` written before the rules were one value
/// still read, and a condition of the lockout given without it is refused
/// by the one check of the rules, before anything is written.
#[test]
fn a_lockout_margin_window_contact_or_heating_season_without_a_lockout_is_refused_before_anything_is_written() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    for key in [
        "window_lockout_heating_margin_k = 1.0",
        "window_contact_heating_c = 15.0",
        "window_lockout_prevailing_c = 15.0",
    ] {
        let config = tiny_config_file(scratch.path(), key);
        let output = std::process::Command::new(octopus_agents())
            .args(["train", "--agent", "bdq", "--quiet", "--episodes", "1", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("octopus-agents runs");
        let said = String::from_utf8_lossy(&output.stderr);
        let name = key.split(' ').next().unwrap();
        assert!(!output.status.success(), "{key}: {said}");
        assert!(
            said.contains(&format!("{name} is a condition of the lockout: set window_lockout_c too")),
            "{key}: {said}"
        );
        assert!(!out.exists());
    }
}
