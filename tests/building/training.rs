//! The agents against the real EnergyPlus: a tiny training run of each,
//! greedy evaluation from the checkpoint, and a killed run resumed with its
//! counters intact. These fail, never skip, when EnergyPlus is missing.

use std::path::Path;
use std::time::Duration;

use octopus::agent::{self, Kind, TrainRequest, TrainingEntry};
use octopus::config::{load_model, ConfigFile, ControllerEntry};
use octopus::{simulate, Simulation};
use octopus_bdq::checkpoint;
use octopus_building_tests::repo_root;

/// A network small enough for CI, learning from the first steps, on one
/// January day per episode.
fn tiny() -> ConfigFile {
    ConfigFile {
        agent: Some(octopus_bdq::Hyperparameters {
            trunk: [32, 16],
            branch_hidden: 16,
            batch_size: 16,
            learning_starts: 16,
            ..Default::default()
        }),
        training: TrainingEntry { periods: vec!["1/9-1/9".into()], checkpoint_every: 1, ..TrainingEntry::default() },
        ..ConfigFile::default()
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

fn csv_episodes(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    text.lines().skip(1).map(|l| l.split(',').next().unwrap().to_owned()).collect()
}

#[tokio::test]
async fn two_short_episodes_of_each_agent_train_and_evaluate() {
    let scratch = tempfile::tempdir().unwrap();
    for kind in [Kind::Bdq, Kind::DdqnHvac] {
        let out = scratch.path().join(kind.name());
        let trained = agent::train(request(kind, 2, &out, false)).await.expect("training runs");
        assert_eq!(trained.episodes, 2);
        assert_eq!(trained.env_steps, 2 * 96);
        assert!(trained.learn_steps > 0);
        assert_eq!(csv_episodes(&out), ["0", "1"]);
        let (_, state) = checkpoint::load(&out.join("checkpoint")).unwrap();
        assert_eq!((state.kind.as_str(), state.episodes), (kind.name(), 2));
        let expected_branches: &[usize] = if kind == Kind::Bdq { &[66, 33, 33, 33] } else { &[66] };
        assert_eq!(state.branch_sizes, expected_branches);

        // Greedy evaluation from the checkpoint, through the same path as
        // `octopus eval`.
        let outcome = simulate(
            Simulation {
                config: ConfigFile::default(),
                model: load_model(&repo_root().join("energyplus_models/octopus_office/octopus_office.toml")).unwrap(),
                weather: "chicago".into(),
                weather_variation: None,
                period: Some("1/10-1/10".into()),
                dir: scratch.path().join(format!("{}-eval", kind.name())),
                energyplus: None,
                record: None,
                connect_timeout_s: None,
                read_timeout_s: None,
            },
            ControllerEntry::Agent { checkpoint: out.join("checkpoint") },
        )
        .await
        .expect("greedy evaluation runs");
        assert_eq!(outcome.controller.summary().steps, 96);
    }
}

#[tokio::test]
async fn a_killed_training_run_resumes_from_its_checkpoint() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("bdq");
    let state_file = out.join("checkpoint").join("state.json");
    let run = tokio::spawn(agent::train(request(Kind::Bdq, 4, &out, false)));
    // Kill it (drop the task, EnergyPlus with it) once one episode is saved.
    let mut waited = Duration::ZERO;
    while !state_file.exists() {
        assert!(waited < Duration::from_secs(120), "no checkpoint appeared");
        tokio::time::sleep(Duration::from_millis(20)).await;
        waited += Duration::from_millis(20);
    }
    run.abort();
    let _ = run.await;
    let (_, saved) = checkpoint::load(&out.join("checkpoint")).unwrap();
    assert!(saved.episodes >= 1 && saved.episodes < 4, "killed after {} episodes", saved.episodes);

    let resumed = agent::train(request(Kind::Bdq, 4, &out, true)).await.expect("the run resumes");
    assert_eq!(resumed.episodes, 4);
    assert_eq!(resumed.env_steps, 4 * 96, "the step counter went on from the checkpoint");
    assert_eq!(csv_episodes(&out), ["0", "1", "2", "3"], "one row per episode, none lost or doubled");

    let again = agent::train(request(Kind::Bdq, 4, &out, false)).await;
    assert!(again.is_err(), "a new run refuses a folder that holds one");
}

#[tokio::test]
async fn the_chosen_state_and_each_episodes_weather_seed_are_recorded_and_checked() {
    let scratch = tempfile::tempdir().unwrap();
    let out = scratch.path().join("ddqn");
    let mut config = tiny();
    let extra = ["occupied", "hour_sin", "hour_cos", "weekday", "outdoor_temperature_next_hour"];
    config.training.state.extend(extra.map(String::from));
    agent::train(TrainRequest { config, ..request(Kind::DdqnHvac, 2, &out, false) }).await.expect("training runs");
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
    let resumed = agent::train(request(Kind::DdqnHvac, 3, &out, true)).await;
    let error = format!("{:#}", resumed.unwrap_err());
    assert!(error.contains("the configuration asks for [outdoor_temperature"), "{error}");
}
