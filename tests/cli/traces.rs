//! A trace says what recorded it: `replay TRACE` needs no flags, a flag
//! overrides its part, and a mismatch names the override, the calendar or
//! the model that changed. Recorded with the real EnergyPlus, replayed
//! without it.

use std::path::{Path, PathBuf};

use crate::repo;
use std::process::{Command, Output};

fn octopus(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_octopus")).current_dir(dir).args(args).output().expect("octopus runs")
}

/// `run --period 1/9-1/10 --record` of `extra`'s building: the trace.
fn recorded(dir: &Path, extra: &[&str]) -> PathBuf {
    let trace = dir.join("two-days.trace");
    let mut args = vec!["run", "--period", "1/9-1/10", "--record", trace.to_str().unwrap()];
    let out = dir.join("run");
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    let output = octopus(&repo(), &args);
    assert!(output.status.success(), "run: {}", String::from_utf8_lossy(&output.stderr));
    trace
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn a_trace_replays_as_recorded_without_flags_and_a_flag_that_changes_the_answers_is_named() {
    let scratch = tempfile::tempdir().unwrap();
    let trace = recorded(scratch.path(), &[]);
    // From elsewhere than where it was recorded.
    let trace = trace.to_str().unwrap();
    let replayed = octopus(&repo(), &["replay", trace]);
    let stdout = String::from_utf8_lossy(&replayed.stdout);
    assert!(replayed.status.success(), "replay without flags: {}", stderr(&replayed));
    assert!(stdout.contains("1/9-1/10 2017 | rule-based: all 194 answers equal the recording"), "{stdout}");
    assert!(stderr(&replayed).contains("as recorded: octopus_office"), "replay says it used the context");

    let setback = octopus(&repo(), &["replay", trace, "--controller", "setback"]);
    let error = stderr(&setback);
    assert!(!setback.status.success(), "another controller answers otherwise: {error}");
    assert!(error.contains("differs from the recording at exchange 0 (t = 0 s, trace line 1)"), "{error}");
    assert!(error.contains("overridden: --controller"), "the override is named: {error}");

    // January 1st, 2017 was a Sunday: the office is empty, the rules differ.
    let calendar = octopus(&repo(), &["replay", trace, "--period", "1/1-1/2"]);
    let error = stderr(&calendar);
    assert!(!calendar.status.success(), "{error}");
    assert!(
        error.contains("the calendar: the recording ran 1/9-1/10 2017, and --period replays 1/1-1/2 2017"),
        "{error}"
    );

    let lab = repo().join("tests/models/lab.toml");
    let other_model = octopus(&repo(), &["replay", trace, "--model", lab.to_str().unwrap()]);
    let error = stderr(&other_model);
    assert!(!other_model.status.success(), "{error}");
    assert!(error.contains(&format!("the model: --model {} is not the recorded model", lab.display())), "{error}");
}

#[test]
fn a_model_changed_since_the_recording_is_named_in_the_mismatch() {
    let scratch = tempfile::tempdir().unwrap();
    let office = repo().join("energyplus_models/octopus_office");
    let model = scratch.path().join("office.toml");
    std::fs::copy(office.join("octopus_office.idf"), scratch.path().join("octopus_office.idf")).unwrap();
    let mapping = std::fs::read_to_string(office.join("octopus_office.toml")).unwrap();
    std::fs::write(&model, &mapping).unwrap();
    let trace = recorded(scratch.path(), &["--model", model.to_str().unwrap()]);
    // The heating setpoint's range now clamps the rule book's 21.1 °C.
    let narrowed = mapping.replace("min = 10.0, max = 32.0, initial = 21.1", "min = 10.0, max = 20.0, initial = 20.0");
    assert_ne!(narrowed, mapping);
    std::fs::write(&model, narrowed).unwrap();
    let replayed = octopus(&repo(), &["replay", trace.to_str().unwrap()]);
    let error = stderr(&replayed);
    assert!(!replayed.status.success(), "{error}");
    assert!(
        error.contains(&format!("the model: the model {} changed since the recording", model.display())),
        "{error}"
    );
}
