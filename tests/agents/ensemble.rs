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
