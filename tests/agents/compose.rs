//! `docker-compose.yml` stays true to the Dockerfile and the command line:
//! no Docker engine runs here, so every service's command is parsed with
//! the binary's own argument parser, and every file it names is loaded.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use clap::Parser;
use octopus::{Cli, Command};
use yaml_rust2::{Yaml, YamlLoader};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `${NAME:-default}` as compose expands it with NAME unset.
fn expand(word: &str) -> String {
    match (word.find("${"), word.find('}')) {
        (Some(start), Some(end)) => {
            let inner = &word[start + 2..end];
            let default = inner.split_once(":-").map(|(_, d)| d).unwrap_or("");
            format!("{}{default}{}", &word[..start], &word[end + 1..])
        }
        _ => word.to_owned(),
    }
}

/// A service's key, its own or through a `<<:` merge key (which compose
/// honours and the YAML parser leaves to us).
fn field<'a>(service: &'a Yaml, key: &str) -> &'a Yaml {
    match &service[key] {
        Yaml::BadValue => &service["<<"][key],
        own => own,
    }
}

#[test]
fn every_compose_service_runs_a_command_the_binary_accepts() {
    let text = std::fs::read_to_string(root().join("docker-compose.yml")).unwrap();
    let docs = YamlLoader::load_from_str(&text).expect("docker-compose.yml is YAML");
    let services = docs[0]["services"].as_hash().expect("a services map");
    // The image's entrypoint is the binary and its working folder the
    // checkout, so commands are octopus's arguments with checkout paths.
    let dockerfile = std::fs::read_to_string(root().join("Dockerfile")).unwrap();
    assert!(
        dockerfile.contains("WORKDIR /octopus")
            && dockerfile.contains("ENTRYPOINT [\"/octopus/target/release/octopus\"]")
    );

    let mut outs = BTreeSet::new();
    let mut configs = BTreeSet::new();
    for (name, service) in services {
        let name = name.as_str().unwrap();
        let volumes: Vec<&str> =
            field(service, "volumes").as_vec().map(|v| v.iter().filter_map(Yaml::as_str).collect()).unwrap_or_default();
        assert_eq!(volumes, ["./runs:/octopus/runs"], "{name}: runs land on the host");
        assert_eq!(field(service, "build").as_str(), Some("."), "{name} builds the Dockerfile");
        let words: Vec<String> = field(service, "command")
            .as_vec()
            .unwrap_or_else(|| panic!("{name}: command is a list"))
            .iter()
            .map(|w| expand(w.as_str().unwrap()))
            .collect();
        let cli = Cli::try_parse_from(std::iter::once("octopus".to_owned()).chain(words.clone()))
            .unwrap_or_else(|e| panic!("{name}: {words:?} does not parse: {e}"));
        let Command::Train(train) = cli.command else { panic!("{name} is not a training run") };
        assert_eq!(train.episodes, 1000, "{name}: the default budget");
        let out = train.out.expect("a new run folder");
        assert!(out.starts_with("runs/sweep"), "{name}: {} is on the volume", out.display());
        assert!(outs.insert(out), "{name} shares its run folder");
        let config = train.config.expect("each service names its configuration");
        let loaded = octopus::config::load_config(&root().join(&config)).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let model = loaded.model.clone().expect("the configuration names the model");
        octopus::config::load_model(&model).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        octopus::config::state_items(&loaded.training.state).unwrap();
        octopus_agents::hyperparameters(&loaded).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        configs.insert(config);
    }
    // The paper's sweeps (five reward rows, four ablation steps), the main
    // table's four agents, the paper's settings, four steps between them
    // and ours, five after ours, ours before its window lockout, ours
    // before its window/HVAC interlock and daylight floor, ours before its
    // window contact, ours in Merced with the heating season alone, ours in
    // Chicago with 0.75 times the PMV penalty, ours in each city before
    // 1.5 times it (settings-window-contact-CITY), and ours in Chicago with
    // the paper's wider network, and both agents in each city before the
    // heating setback.
    assert_eq!(services.len(), 36);
    let expected: BTreeSet<PathBuf> = std::fs::read_dir(root().join("energyplus_models/octopus_office/experiments"))
        .unwrap()
        .map(|e| Path::new("energyplus_models/octopus_office/experiments").join(e.unwrap().file_name()))
        .collect();
    assert_eq!(configs, expected, "one service per experiment configuration");
}
