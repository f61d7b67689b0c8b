//! Models written with HVACTemplate objects, as many hand-written models
//! and example files are: expanded once before the run, over either
//! transport, so that a mapping may name the objects the templates make;
//! and a template named only in a comment is none.

use std::path::Path;

use crate::{last_json, repo, run_one_day};

/// `run --json` of `model` over one winter day on `transport`: its summary.
fn one_day(model: &Path, transport: &str, out: &Path) -> serde_json::Value {
    last_json(&run_one_day(model, transport, out))
}

#[test]
fn a_template_model_runs_on_both_transports_with_sensors_on_the_objects_the_templates_make() {
    let scratch = tempfile::tempdir().unwrap();
    let model = repo().join("tests/models/lab_templates.toml");
    let mut energies = Vec::new();
    for transport in ["bcvtb", "api"] {
        let out = scratch.path().join(transport);
        let json = one_day(&model, transport, &out);
        assert_eq!(json["timing"]["transport"], transport);
        assert_eq!(json["steps"], 96, "{transport}: {json}");
        let energy = json["energy_kwh"].as_f64().unwrap();
        assert!(energy > 0.0, "{transport}: the ideal loads heat the lab in January: {json}");
        energies.push(energy);
        // What ran is what is kept: the expanded model.
        let kept = std::fs::read_to_string(out.join("in.idf")).unwrap();
        let objects = octopus_idf::objects(&kept).unwrap();
        assert!(!objects.iter().any(|o| o.class.to_ascii_lowercase().starts_with("hvactemplate:")), "{transport}");
        assert!(
            objects
                .iter()
                .any(|o| o.is("ZoneHVAC:IdealLoadsAirSystem") && o.name() == Some("LAB 1 Ideal Loads Air System")),
            "{transport}: the copy holds what the templates stand for"
        );
    }
    assert!((energies[0] - energies[1]).abs() <= 1e-9 * energies[0], "the same building: {energies:?}");
}

#[test]
fn a_template_named_in_a_comment_only_runs_through_the_api_with_no_expansion() {
    let scratch = tempfile::tempdir().unwrap();
    let lab = std::fs::read_to_string(repo().join("tests/models/lab.idf")).unwrap();
    std::fs::write(
        scratch.path().join("lab.idf"),
        format!("! Its HVAC could be written as HVACTemplate:Zone:IdealLoadsAirSystem instead.\n{lab}"),
    )
    .unwrap();
    std::fs::copy(repo().join("tests/models/lab.toml"), scratch.path().join("lab.toml")).unwrap();
    let json = one_day(&scratch.path().join("lab.toml"), "api", &scratch.path().join("run"));
    assert_eq!(json["steps"], 96, "{json}");
    let kept = std::fs::read_to_string(scratch.path().join("run/in.idf")).unwrap();
    assert!(kept.contains("! Its HVAC could be written as HVACTemplate"), "not expanded: the comment is kept");
}
