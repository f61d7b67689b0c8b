//! The rule-based fallback end to end: an agent whose network gives NaN
//! (a shipped agent's weights overwritten, in the test) fails every step;
//! `run`, `eval`, `serve`, `train`, `calibrate` and `replay` answer those
//! steps by the rule book and say how many (`--json`, summary.json,
//! episodes.csv, ranking.csv), and with `--fallback none` they stop with
//! the agent's error.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use crate::shipped::{agents, octopus, repo};

/// Chicago's shipped BDQ with every online weight NaN, saved in `dir`.
fn broken_agent(dir: &Path) -> PathBuf {
    let (mut agent, state) = octopus_bdq::checkpoint::load(&agents("chicago").join("bdq")).unwrap();
    let (online, _, _) = agent.stores_mut();
    tch::no_grad(|| {
        for (_, mut weights) in online.variables() {
            let _ = weights.fill_(f64::NAN);
        }
    });
    let broken = dir.join("broken-bdq");
    octopus_bdq::checkpoint::save(&broken, &mut agent, &state, false).unwrap();
    broken
}

fn octopus_in_repo(args: &[&str]) -> Output {
    Command::new(octopus()).current_dir(repo()).args(args).output().expect("octopus runs")
}

fn last_json(output: &Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&output.stdout);
    serde_json::from_str(stdout.lines().last().expect("a JSON line")).expect("one JSON object")
}

#[test]
fn a_nan_agent_is_answered_by_the_rule_book_in_run_and_eval_and_stops_them_with_fallback_none() {
    let scratch = tempfile::tempdir().unwrap();
    let broken = broken_agent(scratch.path());
    let checkpoint = broken.to_str().unwrap();
    for (command, agent) in
        [("run", &["--controller", "bdq", "--checkpoint", checkpoint][..]), ("eval", &["--checkpoint", checkpoint][..])]
    {
        let out = scratch.path().join(command);
        let mut args = vec![command];
        args.extend_from_slice(agent);
        args.extend_from_slice(&["--period", "1/9-1/9", "--json", "--out", out.to_str().unwrap()]);
        let output = octopus_in_repo(&args);
        assert!(output.status.success(), "{command}: {}", String::from_utf8_lossy(&output.stderr));
        let json = last_json(&output);
        // Every exchange, the warm-up's included.
        assert_eq!(json["fallback_steps"], json["exchanges"], "{command}: every answer the rule book's: {json}");
        assert_eq!((json["steps"].as_u64(), json["exchanges"].as_u64()), (Some(96), Some(97)));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["fallback_steps"], 97, "{command}: summary.json says so too");

        let out = scratch.path().join(format!("{command}-none"));
        let mut args = vec![command];
        args.extend_from_slice(agent);
        args.extend_from_slice(&["--period", "1/9-1/9", "--fallback", "none", "--out", out.to_str().unwrap()]);
        let output = octopus_in_repo(&args);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{command} --fallback none: {stderr}");
        assert!(stderr.contains("the agent's network gave NaN"), "{command} --fallback none: {stderr}");
    }
}

#[test]
fn replay_obeys_fallback_a_nan_agent_answers_a_rule_based_recording_as_recorded_unless_none() {
    let scratch = tempfile::tempdir().unwrap();
    let broken = broken_agent(scratch.path());
    let trace = repo().join("tests/traces/office_chicago_january_rule-based.trace");
    let replay = |extra: &[&str]| {
        let mut args = vec!["replay", trace.to_str().unwrap(), "--period", "january", "--controller", "bdq"];
        args.extend_from_slice(&["--checkpoint", broken.to_str().unwrap()]);
        args.extend_from_slice(extra);
        octopus_in_repo(&args)
    };
    // The rule book answers every step the agent fails: the rule-based
    // recording's answers, every one.
    let answered = replay(&[]);
    let stdout = String::from_utf8_lossy(&answered.stdout);
    assert!(answered.status.success(), "{stdout}{}", String::from_utf8_lossy(&answered.stderr));
    assert!(stdout.contains("answers equal the recording"), "{stdout}");
    let json = last_json(&replay(&["--json"]));
    assert_eq!(json["fallback_steps"], json["exchanges"], "replay --json: every answer the rule book's: {json}");
    assert_eq!(json["exchanges"], 2977, "{json}");
    let stopped = replay(&["--fallback", "none"]);
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert!(!stopped.status.success(), "--fallback none: {stderr}");
    assert!(stderr.contains("the agent's network gave NaN"), "--fallback none: {stderr}");
}

/// The error every command stops with under `--fallback none`.
const NAN: &str = "the agent's network gave NaN";

#[test]
fn serve_answers_a_nan_agent_by_the_rule_book_and_stops_with_fallback_none() {
    let scratch = tempfile::tempdir().unwrap();
    let broken = broken_agent(scratch.path());
    for (label, fallback) in [("answered", None), ("stopped", Some("none"))] {
        let dir = scratch.path().join(label);
        let mut args = vec!["serve", "--controller", "bdq", "--checkpoint", broken.to_str().unwrap()];
        args.extend_from_slice(&["--period", "1/9-1/9", "--json", "--workdir", dir.to_str().unwrap()]);
        if let Some(fallback) = fallback {
            args.extend_from_slice(&["--fallback", fallback]);
        }
        let mut serve = Command::new(octopus())
            .current_dir(repo())
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("octopus serve starts");
        let mut lines = BufReader::new(serve.stdout.take().unwrap()).lines().map_while(Result::ok);
        let command = lines
            .find_map(|line| line.strip_prefix("  ").filter(|c| c.starts_with("cd ")).map(str::to_owned))
            .expect("serve prints the EnergyPlus command");
        // EnergyPlus as a person starts it; under `none` it loses its server.
        let _ = Command::new("sh").args(["-c", &command]).stdout(Stdio::null()).stderr(Stdio::null()).status();
        let rest: Vec<String> = lines.collect();
        let output = serve.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        match fallback {
            None => {
                assert!(output.status.success(), "serve: {stderr}");
                let json: serde_json::Value =
                    serde_json::from_str(rest.last().expect("a JSON line")).expect("one JSON object");
                assert_eq!(json["fallback_steps"], json["exchanges"], "serve: every answer the rule book's: {json}");
                assert_eq!(json["exchanges"], 97, "{json}");
            }
            Some(_) => {
                assert!(!output.status.success(), "serve --fallback none: {stderr}");
                assert!(stderr.contains(NAN), "serve --fallback none: {stderr}");
            }
        }
    }
}

/// The main BDQ settings over one January day, starting from `agent`, the
/// actor catching up with the learner every `sync_steps` steps.
fn one_day_training_config(dir: &Path, agent: &Path, sync_steps: &str) -> PathBuf {
    let main = repo().join("energyplus_models/octopus_office/experiments/main/ours-chicago.toml");
    let text = std::fs::read_to_string(main).unwrap();
    let model = repo().join("energyplus_models/octopus_office/octopus_office.toml");
    let text = text
        .replace("model = \"../../octopus_office.toml\"", &format!("model = {:?}", model.to_str().unwrap()))
        .replace("periods = [\"january\", \"july\"]", "periods = [\"1/9-1/9\"]")
        .replace("keep_checkpoints = true", "keep_checkpoints = false")
        .replace(
            "[training]\n",
            &format!("[training]\nwarm_start = {:?}\nlearner_sync_steps = {sync_steps}\n", agent.to_str().unwrap()),
        );
    assert!(text.contains("1/9-1/9") && text.contains("warm_start"), "the main settings changed shape");
    let config = dir.join("train.toml");
    std::fs::write(&config, text).unwrap();
    config
}

#[test]
fn train_answers_a_nan_agent_by_the_rule_book_and_stops_with_fallback_none() {
    let scratch = tempfile::tempdir().unwrap();
    let broken = broken_agent(scratch.path());
    // The learner beside EnergyPlus (the main settings) acts through an
    // actor's copy of the network, in turn (0) through the agent's own.
    for sync_steps in ["96", "0"] {
        let dir = scratch.path().join(format!("sync-{sync_steps}"));
        std::fs::create_dir(&dir).unwrap();
        let config = one_day_training_config(&dir, &broken, sync_steps);
        let train = |out: &Path, extra: &[&str]| {
            let mut args = vec!["train", "--agent", "bdq", "--episodes", "1", "--quiet", "--config"];
            args.extend_from_slice(&[config.to_str().unwrap(), "--out", out.to_str().unwrap()]);
            args.extend_from_slice(extra);
            octopus_in_repo(&args)
        };
        let out = dir.join("answered");
        let output = train(&out, &[]);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert!(output.status.success(), "train ({sync_steps}): {}", String::from_utf8_lossy(&output.stderr));
        assert!(stdout.contains("97 answered by the rule book"), "train ({sync_steps}) says so: {stdout}");
        let mut episodes = csv::Reader::from_path(out.join("episodes.csv")).unwrap();
        let fallback = episodes.headers().unwrap().iter().position(|name| name == "fallback_steps").unwrap();
        let rows: Vec<csv::StringRecord> = episodes.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), 1);
        assert_eq!(&rows[0][fallback], "97", "episodes.csv counts every exchange the rule book answered");

        let output = train(&dir.join("stopped"), &["--fallback", "none"]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "train ({sync_steps}) --fallback none: {stderr}");
        assert!(stderr.contains(NAN), "train ({sync_steps}) --fallback none: {stderr}");
        assert!(!stderr.contains("retrying"), "the agent's own failure is not tried again: {stderr}");
    }
}

#[test]
fn calibrate_answers_a_nan_agent_by_the_rule_book_and_stops_with_fallback_none() {
    let scratch = tempfile::tempdir().unwrap();
    let broken = broken_agent(scratch.path());
    let model = repo().join("energyplus_models/octopus_office/octopus_office.toml");
    // One point, one day; the checkpoint relative to the file, as a user
    // keeps them side by side.
    let file = scratch.path().join("calibration.toml");
    std::fs::write(
        &file,
        format!(
            "model = {:?}\ncontroller = {{ kind = \"agent\", checkpoint = \"broken-bdq\" }}\n\
             [[parameter]]\nname = \"infiltration\"\nobject_type = \"ZoneInfiltration:DesignFlowRate\"\n\
             object = \"Office Infiltration\"\nfield = \"Design Flow Rate\"\nvalues = [0.05]\n\
             [[case]]\nweather = \"chicago\"\nperiod = \"1/9-1/9\"\npmv_mean = {{ value = 0.0, tolerance = 1.0 }}\n",
            model.to_str().unwrap()
        ),
    )
    .unwrap();
    assert_eq!(broken, scratch.path().join("broken-bdq"));
    let calibrate = |out: &Path, extra: &[&str]| {
        let mut args = vec!["calibrate", file.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        octopus_in_repo(&args)
    };
    let out = scratch.path().join("answered");
    let output = calibrate(&out, &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "calibrate: {stderr}");
    assert!(stderr.contains("the controller failed in 1 of 1 points"), "calibrate says so: {stderr}");
    let mut ranking = csv::Reader::from_path(out.join("ranking.csv")).unwrap();
    let fallback = ranking.headers().unwrap().iter().position(|name| name == "fallback_steps").unwrap();
    let rows: Vec<csv::StringRecord> = ranking.records().map(Result::unwrap).collect();
    assert_eq!(&rows[0][fallback], "97", "ranking.csv counts the point's fallback steps");
    let summaries: Vec<PathBuf> =
        walk(&out.join("points")).into_iter().filter(|p| p.ends_with("summary.json")).collect();
    assert_eq!(summaries.len(), 1, "one summary.json a point and case: {summaries:?}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summaries[0]).unwrap()).unwrap();
    assert_eq!(summary["fallback_steps"], 97, "{summary}");

    let out = scratch.path().join("stopped");
    let output = calibrate(&out, &["--fallback", "none"]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "calibrate --fallback none: {stderr}");
    assert!(stderr.contains(NAN), "calibrate --fallback none: {stderr}");
}

/// Every file under `dir`.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().map(Result::unwrap) {
        let path = entry.path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files
}
