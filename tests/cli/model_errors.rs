//! A model EnergyPlus refuses: the error quotes EnergyPlus's own reason,
//! the same lines over either transport.

use crate::repo;
use std::process::Command;

/// The lines of `stderr` that quote EnergyPlus's `.err` file.
fn quoted(stderr: &str) -> Vec<String> {
    stderr
        .lines()
        .map(|line| line.split_whitespace().collect::<Vec<_>>().join(" "))
        .filter(|line| {
            line.starts_with("** Severe **") || line.starts_with("** Fatal **") || line.starts_with("** ~~~ **")
        })
        .collect()
}

#[test]
fn a_model_energyplus_refuses_fails_quoting_its_reason_alike_over_both_transports() {
    let scratch = tempfile::tempdir().unwrap();
    let lab = std::fs::read_to_string(repo().join("tests/models/lab.idf")).unwrap();
    let broken = lab.replace(
        "  0.05;                    !- Design Flow Rate {m3/s}",
        "  lots;                    !- Design Flow Rate {m3/s}",
    );
    assert_ne!(broken, lab, "the lab's infiltration line changed shape");
    std::fs::write(scratch.path().join("lab.idf"), broken).unwrap();
    std::fs::copy(repo().join("tests/models/lab.toml"), scratch.path().join("lab.toml")).unwrap();
    let mut quotes = Vec::new();
    for transport in ["bcvtb", "api"] {
        let output = Command::new(env!("CARGO_BIN_EXE_octopus"))
            .args(["run", "--period", "1/9-1/9", "--transport", transport, "--model"])
            .arg(scratch.path().join("lab.toml"))
            .arg("--out")
            .arg(scratch.path().join(transport))
            .output()
            .expect("octopus runs");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{transport}: {stderr}");
        let lines = quoted(&stderr);
        assert!(lines.iter().any(|l| l.starts_with("** Fatal **")), "{transport} quotes the fatal line: {stderr}");
        assert!(
            lines.iter().any(|l| l.starts_with("** Severe **") && l.contains("ZoneInfiltration:DesignFlowRate")),
            "{transport} names the object EnergyPlus refused: {stderr}"
        );
        quotes.push(lines);
    }
    assert_eq!(quotes[0], quotes[1], "the same reason over both transports");
}

#[test]
fn an_unknown_weather_is_refused_with_the_names_there_are() {
    let scratch = tempfile::tempdir().unwrap();
    for (command, folder) in [("run", "--out"), ("serve", "--workdir")] {
        let output = Command::new(env!("CARGO_BIN_EXE_octopus"))
            .args([command, "--weather", "chicgo", "--period", "1/9-1/9", folder])
            .arg(scratch.path().join(command))
            .output()
            .expect("octopus runs");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{command}: {stderr}");
        assert!(stderr.contains("unknown weather \"chicgo\": neither a bundled name ("), "{command}: {stderr}");
        assert!(stderr.contains("chicago") && stderr.contains("merced"), "{command}: the names: {stderr}");
    }
}
