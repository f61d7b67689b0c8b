//! Models written as epJSON, EnergyPlus's JSON form: converted once to the
//! IDF they stand for by the shipped ConvertInputFormat, then mapped, edited
//! and run as any IDF is, over either transport.

use crate::{last_json, repo, run_one_day};

#[test]
fn an_epjson_model_runs_on_both_transports_as_the_idf_it_was_written_from() {
    let scratch = tempfile::tempdir().unwrap();
    let mut energies = Vec::new();
    for transport in ["bcvtb", "api"] {
        let json = last_json(&run_one_day(
            &repo().join("tests/models/lab_epjson.toml"),
            transport,
            &scratch.path().join(transport),
        ));
        let idf = last_json(&run_one_day(
            &repo().join("tests/models/lab.toml"),
            transport,
            &scratch.path().join(format!("{transport}-idf")),
        ));
        assert_eq!(json["steps"], 96, "{transport}: {json}");
        let energy = json["energy_kwh"].as_f64().unwrap();
        assert!(energy > 0.0, "{transport}: the ideal loads heat the lab in January: {json}");
        let from_idf = idf["energy_kwh"].as_f64().unwrap();
        assert!((energy - from_idf).abs() <= 1e-9 * from_idf, "{transport}: {energy} against the IDF's {from_idf}");
        // What ran is an IDF, with the lab's objects.
        let kept = std::fs::read_to_string(scratch.path().join(transport).join("in.idf")).unwrap();
        let objects = octopus_idf::objects(&kept).unwrap();
        assert!(objects.iter().any(|o| o.is("Zone") && o.name() == Some("LAB 1")), "{transport}");
        energies.push(energy);
    }
    assert!((energies[0] - energies[1]).abs() <= 1e-9 * energies[0], "the same building: {energies:?}");
}

#[test]
fn a_malformed_epjson_model_is_named_with_where_its_json_breaks() {
    let scratch = tempfile::tempdir().unwrap();
    let lab = std::fs::read_to_string(repo().join("tests/models/lab.epJSON")).unwrap();
    let cut = &lab[..lab.len() / 2];
    std::fs::write(scratch.path().join("cut.epJSON"), cut).unwrap();
    let mapping = std::fs::read_to_string(repo().join("tests/models/lab_epjson.toml")).unwrap();
    std::fs::write(scratch.path().join("cut.toml"), mapping.replace("lab.epJSON", "cut.epJSON")).unwrap();
    let output = run_one_day(&scratch.path().join("cut.toml"), "api", &scratch.path().join("run"));
    let said = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{said}");
    assert!(said.contains("cut.epJSON") && said.contains("the model is not JSON: EOF while parsing"), "{said}");
}
