//! The trained agents that ship with the office, as a new user meets them,
//! through the `octopus` binary, which hands agent commands to
//! `octopus-agents`: `compare --json` runs them beside the baselines and
//! prints one JSON object whose savings agree with its own energies, and an
//! agent is refused, with what differs, by a building it was not trained for.

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `octopus` binary beside this package's `octopus-agents`: the
/// workspace's `cargo test` builds both, and the API worker beside them
/// (`tests/cosim`), which `--transport api` finds there.
pub fn octopus() -> PathBuf {
    let octopus = Path::new(env!("CARGO_BIN_EXE_octopus-agents")).with_file_name("octopus");
    assert!(octopus.is_file(), "{} is missing: run the workspace's tests (scripts/test.sh)", octopus.display());
    octopus
}

pub fn agents(city: &str) -> PathBuf {
    repo().join("energyplus_models/octopus_office/agents").join(city)
}

/// `compare --json` of a city's shipped agents beside the baselines over
/// `period`: its JSON summary, and the line it was read from.
fn compare_shipped(city: &str, period: &str, out: &Path) -> (serde_json::Value, String) {
    let output = Command::new(octopus())
        .current_dir(repo())
        .args(["compare", "--bdq"])
        .arg(agents(city).join("bdq"))
        .arg("--ddqn")
        .arg(agents(city).join("ddqn-hvac"))
        .args(["--weather", city, "--period", period, "--json", "--out"])
        .arg(out)
        .output()
        .expect("octopus runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{city} {period}: {}\n{stdout}", String::from_utf8_lossy(&output.stderr));
    let last = stdout.lines().last().expect("a JSON line").to_owned();
    let json = serde_json::from_str(&last).expect("the last line is one JSON object");
    (json, last)
}

#[test]
fn compare_json_runs_the_shipped_agents_beside_the_baselines() {
    let scratch = tempfile::tempdir().unwrap();
    for city in ["chicago", "merced"] {
        let (json, last) = compare_shipped(city, "1/9-1/10", &scratch.path().join(city));
        for controller in ["rule-based", "setback", "ddqn-hvac", "bdq"] {
            let run = &json[controller];
            for key in
                ["energy_kwh", "hvac_kwh", "lights_kwh", "pmv", "illuminance", "co2", "steps", "controller", "kpis"]
            {
                assert!(!run[key].is_null(), "{city}: {controller} has no {key}: {last}");
            }
            assert_eq!(run["steps"], 192, "{city}: two days of 15-minute steps");
        }
        let energy = |controller: &str| json[controller]["energy_kwh"].as_f64().unwrap();
        for (key, baseline) in [("saved_vs_rule_based", "rule-based"), ("saved_vs_ddqn_hvac", "ddqn-hvac")] {
            let saved = json[key].as_f64().unwrap_or_else(|| panic!("{city}: no {key}: {last}"));
            let expected = (energy(baseline) - energy("bdq")) / energy(baseline);
            assert!((saved - expected).abs() < 1e-9, "{city}: {key} {saved} against {expected}");
        }
        assert!(json["bdq"]["controller"].as_str().unwrap().starts_with("bdq"), "{last}");
    }
}

/// The shipped agents are the ones the report's main table measured: each
/// controller's energy within 0.1 kWh and its violation rates within 0.1
/// points of the committed comparison (`results/data/comparisons/main-*`),
/// over each city's January and July. A change that moves a shipped
/// agent's decisions, or the building under them, fails here.
#[test]
fn the_shipped_agents_give_the_committed_main_table() {
    let scratch = tempfile::tempdir().unwrap();
    let committed = repo().join("energyplus_models/octopus_office/results/data/comparisons");
    for city in ["chicago", "merced"] {
        for period in ["january", "july"] {
            let (json, _) = compare_shipped(city, period, &scratch.path().join(format!("{city}-{period}")));
            for controller in ["rule-based", "setback", "ddqn-hvac", "bdq"] {
                let file = committed.join(format!("main-{city}-{period}/{controller}.json"));
                let table: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
                let (now, then) = (&json[controller], &table);
                let case = format!("{city} {period} {controller}");
                let energy = |run: &serde_json::Value| run["energy_kwh"].as_f64().unwrap();
                assert!(
                    (energy(now) - energy(then)).abs() <= 0.1,
                    "{case}: {} kWh against {}",
                    energy(now),
                    energy(then)
                );
                for measure in ["pmv", "illuminance", "co2"] {
                    let rate = |run: &serde_json::Value| 100.0 * run[measure]["violation_rate"].as_f64().unwrap();
                    assert!(
                        (rate(now) - rate(then)).abs() <= 0.1,
                        "{case}: {measure} {} % against {} %",
                        rate(now),
                        rate(then)
                    );
                }
            }
        }
    }
}

fn replay(trace: &str, controller: &[&str]) -> std::process::Output {
    Command::new(octopus())
        .current_dir(repo())
        .arg("replay")
        .arg(repo().join("tests/traces").join(trace))
        .args(controller)
        .args(["--period", "january"])
        .output()
        .expect("octopus runs")
}

/// The recorded Januarys of the office (scripts/record-traces.sh) replay
/// without EnergyPlus to the same answers: a change that moves a shipped
/// agent's decisions, or the rule-based baseline's, fails here in seconds.
#[test]
fn the_shipped_agents_and_the_rule_book_answer_their_recorded_januarys_as_recorded() {
    let mut cases = vec![("office_chicago_january_rule-based.trace".to_owned(), Vec::<String>::new())];
    for city in ["chicago", "merced"] {
        for agent in ["bdq", "ddqn-hvac"] {
            let checkpoint = agents(city).join(agent).display().to_string();
            let args = ["--controller", agent, "--checkpoint", &checkpoint, "--weather", city];
            cases.push((format!("office_{city}_january_{agent}.trace"), args.iter().map(|a| a.to_string()).collect()));
        }
    }
    for (trace, args) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let output = replay(trace, &args);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(output.status.success(), "{trace}: {}", String::from_utf8_lossy(&output.stderr));
        assert!(stdout.contains("all 2978 answers equal the recording"), "{trace}: {stdout}");
    }
}

#[test]
fn a_replay_by_another_agent_names_the_first_answer_that_differs() {
    let checkpoint = agents("merced").join("bdq").display().to_string();
    let output = replay("office_chicago_january_bdq.trace", &["--controller", "bdq", "--checkpoint", &checkpoint]);
    assert!(!output.status.success(), "Merced's agent does not answer as Chicago's did");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("differs from the recording at exchange"), "{stderr}");
    assert!(stderr.contains("the controller answered") && stderr.contains("where the recording has"), "{stderr}");
}

#[test]
fn compare_without_an_agent_runs_the_baselines_on_the_varied_weather_it_is_given() {
    // What `scripts/experiments.sh select` needs: rule-based's comfort and
    // energy on validation weather, with no agent to compare yet.
    let scratch = tempfile::tempdir().unwrap();
    let run = |seed: &str| {
        let out = scratch.path().join(seed);
        let output = Command::new(octopus())
            .current_dir(repo())
            .args(["compare", "--weather", "chicago", "--period", "1/9-1/9", "--weather-seed", seed, "--json", "--out"])
            .arg(&out)
            .output()
            .expect("octopus runs");
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(output.status.success(), "{}\n{stdout}", String::from_utf8_lossy(&output.stderr));
        let json: serde_json::Value = serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap();
        let controllers: Vec<&String> = json.as_object().unwrap().keys().collect();
        assert_eq!(controllers, ["rule-based", "setback"], "the baselines alone, no savings: {json}");
        json["rule-based"]["energy_kwh"].as_f64().unwrap()
    };
    let (validation, other) = (run("1000001"), run("1000002"));
    assert!(validation > 0.0 && validation != other, "the seed varies the weather: {validation} and {other} kWh");
}

#[test]
fn a_shipped_agent_is_refused_by_a_building_it_was_not_trained_for() {
    let output = Command::new(octopus())
        .current_dir(repo())
        .args(["eval", "--checkpoint"])
        .arg(agents("chicago").join("bdq"))
        .arg("--model")
        .arg(repo().join("energyplus_models/test_zone/test_zone.toml"))
        .args(["--period", "1/9-1/9"])
        .output()
        .expect("octopus runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("does not fit") && stderr.contains("needs the occupants sensor"), "{stderr}");
}

#[test]
fn octopus_links_no_libtorch_and_octopus_agents_does() {
    let needed = |binary: &Path| {
        let output = Command::new("ldd").arg(binary).output().expect("ldd runs");
        String::from_utf8_lossy(&output.stdout).into_owned()
    };
    let octopus = needed(&octopus());
    assert!(!octopus.contains("libtorch") && !octopus.contains("libc10"), "{octopus}");
    let agents = needed(Path::new(env!("CARGO_BIN_EXE_octopus-agents")));
    assert!(agents.contains("libtorch_cpu"), "{agents}");
}

#[test]
fn an_agent_command_without_octopus_agents_says_what_is_missing() {
    let scratch = tempfile::tempdir().unwrap();
    let lonely = scratch.path().join("octopus");
    std::fs::copy(octopus(), &lonely).unwrap();
    let output = Command::new(&lonely).args(["eval", "--checkpoint", "ck"]).output().expect("octopus runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("octopus-agents") && stderr.contains("cargo build --release"), "{stderr}");
}

#[test]
fn a_misspelt_agent_setting_is_named_with_its_file_and_leaves_no_run_folder() {
    let scratch = tempfile::tempdir().unwrap();
    let config = scratch.path().join("bad.toml");
    std::fs::write(&config, "[agent]\nlearning_rat = 0.1\n").unwrap();
    let out = scratch.path().join("run");
    let output = Command::new(octopus())
        .args(["train", "--agent", "bdq", "--episodes", "1", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("octopus runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("bad.toml") && stderr.contains("unknown field `learning_rat`"), "{stderr}");
    assert!(!out.exists(), "nothing was written");
}

#[test]
fn train_seed_overrides_the_configurations_seed() {
    let scratch = tempfile::tempdir().unwrap();
    let config = scratch.path().join("one-day.toml");
    std::fs::write(&config, "[agent]\nseed = 3\n[training]\nperiods = [\"1/9-1/9\"]\n").unwrap();
    let out = scratch.path().join("run");
    let output = Command::new(octopus())
        .current_dir(repo())
        .args(["train", "--agent", "ddqn-hvac", "--episodes", "1", "--quiet", "--seed", "7", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("octopus runs");
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("checkpoint/state.json")).unwrap()).unwrap();
    assert_eq!(state["hyperparameters"]["seed"], 7, "the flag's seed, not the file's 3");
}
