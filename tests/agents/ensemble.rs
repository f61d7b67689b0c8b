//! Ensembles as a user writes them: a folder with `ensemble.toml` naming
//! checkpoint folders runs wherever one agent's folder does, and members
//! trained unalike are refused with what differs (that an ensemble acts on
//! its members' mean Q-values is tests/building/training.rs's test).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::shipped::{agents, octopus, repo};

fn ensemble(dir: &Path, members: &[PathBuf]) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let names: Vec<String> = members.iter().map(|m| format!("{:?}", m.display().to_string())).collect();
    std::fs::write(dir.join("ensemble.toml"), format!("members = [{}]\n", names.join(", "))).unwrap();
    dir.to_owned()
}

fn eval(checkpoint: &Path, weather: &str, out: &Path) -> Output {
    Command::new(octopus())
        .current_dir(repo())
        .args(["eval", "--checkpoint"])
        .arg(checkpoint)
        .args(["--weather", weather, "--period", "1/9-1/9", "--json", "--out"])
        .arg(out)
        .output()
        .expect("octopus runs")
}

#[test]
fn an_ensemble_of_agents_trained_unalike_or_of_none_is_refused() {
    let scratch = tempfile::tempdir().unwrap();
    // Merced's agent trained with the heating season's lockout, Chicago's without.
    let mixed = ensemble(&scratch.path().join("mixed"), &[agents("chicago").join("bdq"), agents("merced").join("bdq")]);
    let output = eval(&mixed, "chicago", &scratch.path().join("mixed-run"));
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("merced/bdq")
            && stderr.contains("was not trained like")
            && stderr.contains("window.prevailing_c: 15 against none"),
        "{stderr}"
    );

    let empty = ensemble(&scratch.path().join("empty"), &[]);
    let output = eval(&empty, "chicago", &scratch.path().join("empty-run"));
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("ensemble.toml names no members"), "{stderr}");
}

#[test]
fn ensemble_names_members_trained_alike_and_refuses_others_before_writing_anything() {
    let scratch = tempfile::tempdir().unwrap();
    let make = |out: &Path, members: &[PathBuf]| {
        Command::new(octopus()).current_dir(repo()).args(["ensemble", "--out"]).arg(out).args(members).output().unwrap()
    };
    let bdq = agents("chicago").join("bdq");
    let two = scratch.path().join("two");
    let made = make(&two, &[bdq.clone(), bdq.clone()]);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let written = std::fs::read_to_string(two.join("ensemble.toml")).unwrap();
    let member = bdq.canonicalize().unwrap().display().to_string();
    assert_eq!(written.matches(&member).count(), 2, "{written}");
    let output = eval(&two, "chicago", &scratch.path().join("two-run"));
    assert!(output.status.success(), "the file runs: {}", String::from_utf8_lossy(&output.stderr));

    let mixed = scratch.path().join("mixed");
    let refused = make(&mixed, &[bdq, agents("merced").join("bdq")]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success() && stderr.contains("window.prevailing_c: 15 against none"), "{stderr}");
    assert!(!mixed.exists(), "nothing is written for members trained unalike");
}
