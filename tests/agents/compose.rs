//! `docker-compose.yml` and `docker-stack.yml` stay true to the Dockerfile
//! and the command line: CI runs no Docker engine (scripts/docker-check.sh
//! builds and runs them for real), so the Dockerfile's stages and arguments
//! are read, every service's command is parsed with the binary's own
//! argument parser, every file it names is loaded, and the image's
//! entrypoint is run on a stand-in binary.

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

/// The Dockerfile's two stages and its bases' defaults: a build stage on
/// `BUILDER`, and a runtime stage on `RUNTIME` that holds what the build
/// staged and no toolchain, runs as a user of its own with the run folders
/// on a volume, and enters through the resuming entrypoint in the folder
/// that holds the bundled models, so commands are octopus's arguments with
/// checkout paths.
fn dockerfile_bases() -> (String, String) {
    let dockerfile = std::fs::read_to_string(root().join("Dockerfile")).unwrap();
    let default = |name: &str| {
        let line = dockerfile.lines().find(|l| l.starts_with(&format!("ARG {name}="))).expect("an ARG for each base");
        line.split_once('=').unwrap().1.to_owned()
    };
    let stages: Vec<&str> = dockerfile.split("\nFROM ").skip(1).collect();
    assert_eq!(stages.len(), 2, "a build stage and a runtime stage");
    assert!(stages[0].starts_with("${BUILDER} AS build"), "{}", stages[0]);
    let runtime = stages[1];
    assert!(runtime.starts_with("${RUNTIME}\n"), "{runtime}");
    assert!(runtime.contains("COPY --from=build /stage/ /"), "the runtime takes what the build staged");
    for absent in ["cargo", "COPY . .", "target/"] {
        assert!(!runtime.contains(absent), "the runtime stage has no {absent}");
    }
    for line in
        ["USER octopus", "WORKDIR /octopus", "VOLUME /octopus/runs", "ENTRYPOINT [\"/octopus/bin/octopus-container\"]"]
    {
        assert!(runtime.lines().any(|l| l == line), "the runtime stage has {line}");
    }
    (default("BUILDER"), default("RUNTIME"))
}

#[test]
fn the_stack_file_deploys_every_compose_service_on_a_volume_restarting_on_failure() {
    let load =
        |file: &str| YamlLoader::load_from_str(&std::fs::read_to_string(root().join(file)).unwrap()).unwrap().remove(0);
    let (compose, stack) = (load("docker-compose.yml"), load("docker-stack.yml"));
    let names = |doc: &Yaml| -> BTreeSet<String> {
        doc["services"].as_hash().unwrap().keys().map(|k| k.as_str().unwrap().to_owned()).collect()
    };
    assert_eq!(names(&stack), names(&compose), "docker-stack.yml names every compose service");
    for (name, service) in stack["services"].as_hash().unwrap() {
        let volumes: Vec<&str> = service["volumes"].as_vec().unwrap().iter().filter_map(Yaml::as_str).collect();
        assert_eq!(
            volumes,
            ["runs:/octopus/runs"],
            "{name:?}: on the stack's volume, where the compose file's ./runs was"
        );
        assert_eq!(service["deploy"]["restart_policy"]["condition"].as_str(), Some("on-failure"), "{name:?}");
    }
    assert!(stack["volumes"]["runs"] != Yaml::BadValue, "the stack declares its volume");
}

/// The entrypoint on a stand-in octopus that prints its arguments.
fn entrypoint(args: &[&str]) -> String {
    let output = std::process::Command::new(root().join("scripts/container-entrypoint.sh"))
        .args(args)
        .env("OCTOPUS_BIN", "echo")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout).unwrap().trim().to_owned()
}

#[test]
fn the_images_entrypoint_resumes_a_training_run_that_has_a_checkpoint() {
    let scratch = tempfile::tempdir().unwrap();
    let run = scratch.path().join("run");
    let run = run.to_str().unwrap();
    let train = ["train", "--agent", "bdq", "--episodes", "3", "--out", run, "--quiet"];
    assert_eq!(entrypoint(&train), train.join(" "), "a new run starts as given");
    std::fs::create_dir_all(scratch.path().join("run/checkpoint")).unwrap();
    assert_eq!(entrypoint(&train), train.join(" "), "a folder without a checkpoint is left to train to judge");
    std::fs::write(scratch.path().join("run/checkpoint/state.json"), "{}").unwrap();
    let cases: [(&[&str], String); 3] = [
        (&train, format!("train --agent bdq --episodes 3 --resume {run} --quiet")),
        (&["train", &format!("--out={run}"), "--episodes", "3"], format!("train --resume {run} --episodes 3")),
        (&["run", "--out", run], format!("run --out {run}")),
    ];
    for (args, expected) in cases {
        assert_eq!(entrypoint(args), expected, "{args:?}");
    }
}

#[test]
fn every_compose_service_runs_a_command_the_binary_accepts() {
    let text = std::fs::read_to_string(root().join("docker-compose.yml")).unwrap();
    let docs = YamlLoader::load_from_str(&text).expect("docker-compose.yml is YAML");
    let services = docs[0]["services"].as_hash().expect("a services map");
    let (builder, runtime) = dockerfile_bases();

    let mut outs = BTreeSet::new();
    let mut configs = BTreeSet::new();
    for (name, service) in services {
        let name = name.as_str().unwrap();
        let volumes: Vec<&str> =
            field(service, "volumes").as_vec().map(|v| v.iter().filter_map(Yaml::as_str).collect()).unwrap_or_default();
        assert_eq!(volumes, ["./runs:/octopus/runs"], "{name}: runs land on the host");
        assert_eq!(field(service, "init").as_bool(), Some(true), "{name}: stop ends the run at once");
        let build = field(service, "build");
        assert_eq!(build["context"].as_str(), Some("."), "{name} builds the Dockerfile");
        let arg = |key: &str| build["args"][key].as_str().map(expand);
        assert_eq!(arg("BUILDER").as_deref(), Some(builder.as_str()), "{name}: the Dockerfile's default builder");
        assert_eq!(arg("RUNTIME").as_deref(), Some(runtime.as_str()), "{name}: the Dockerfile's default runtime");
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
        let loaded =
            octopus_env::config::load_config(&root().join(&config)).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let model = loaded.model.clone().expect("the configuration names the model");
        let model = octopus_env::config::load_model(&model).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        // The DDQN-HVAC baseline's files are ddqn-*.toml; every other one is BDQ's.
        let file = config.file_name().unwrap().to_str().unwrap();
        let kind = if file.starts_with("ddqn-") { "ddqn-hvac" } else { "bdq" };
        assert_eq!(train.agent, kind, "{name}: {file} configures the {kind} agent");
        // Every check `octopus train` makes before it writes anything.
        let kind = octopus_agents::Kind::parse(&train.agent).unwrap();
        octopus_agents::train::check_configuration(kind, &loaded, &model, train.episodes)
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        configs.insert(config);
    }
    // main/: the main table's four agents; tuning/: DDQN-HVAC's four
    // equal-tuning candidates; sweeps/: the paper's sweeps (five reward
    // rows, four ablation steps) and its settings; tried/: the steps
    // between the paper's settings and ours, the variants after ours, and
    // both agents before the heating setback.
    assert_eq!(services.len(), 40);
    let experiments = Path::new("energyplus_models/octopus_office/experiments");
    let mut expected = BTreeSet::new();
    for folder in ["main", "tuning", "sweeps", "tried"] {
        for entry in std::fs::read_dir(root().join(experiments).join(folder)).unwrap() {
            expected.insert(experiments.join(folder).join(entry.unwrap().file_name()));
        }
    }
    let loose: Vec<_> = std::fs::read_dir(root().join(experiments))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    assert!(loose.is_empty(), "every configuration sits in main/, tuning/, sweeps/ or tried/: {loose:?}");
    assert_eq!(configs, expected, "one service per experiment configuration");
}
