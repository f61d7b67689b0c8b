//! The rule-based fallback end to end: an agent whose network gives NaN
//! (a shipped agent's weights overwritten, in the test) fails every step;
//! `run`, `eval` and `replay` answer those steps by the rule book and say
//! how many in `--json`, and with `--fallback none` they stop with the
//! agent's error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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
    let stopped = replay(&["--fallback", "none"]);
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert!(!stopped.status.success(), "--fallback none: {stderr}");
    assert!(stderr.contains("the agent's network gave NaN"), "--fallback none: {stderr}");
}
