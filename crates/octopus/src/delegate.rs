//! Delegation to `octopus-agents`. Loading libtorch costs every process
//! about 0.2 s at start and 0.08 s at exit, a third of a co-simulated month,
//! so the `octopus` binary links none; a command that runs a trained agent
//! replaces this process (exec) with the `octopus-agents` binary beside it,
//! with the same arguments, before anything has started.

use std::ffi::OsString;
use std::path::PathBuf;

use anyhow::{Context, Error};

use crate::cli::{Command, Common};
use octopus_env::config::load_config;

/// The binary with the agent commands, built beside `octopus`.
pub const AGENTS_BINARY: &str = "octopus-agents";

/// Whether `command` runs a trained agent: train, eval and compare always;
/// run, replay and serve when their controller is one, by flag or
/// configuration, and calibrate when its file's is.
pub fn needs_agents(command: &Command) -> bool {
    match command {
        Command::Train(_) | Command::Eval(_) | Command::Compare(_) | Command::Export(_) | Command::Ensemble(_) => true,
        Command::Run(args) => controller_is_an_agent(&args.common),
        Command::Replay(args) => controller_is_an_agent(&args.common),
        Command::Serve(args) => controller_is_an_agent(&args.common),
        Command::Calibrate(args) => crate::calibrate::runs_an_agent(&args.file),
        Command::Report(_) | Command::Models(_) | Command::Select(_) => false,
    }
}

fn controller_is_an_agent(common: &Common) -> bool {
    match common.controller.as_deref() {
        Some(name) => matches!(name, "bdq" | "ddqn-hvac" | "agent"),
        // Without --controller the configuration decides; one that cannot
        // be read stays here, where `run` reports why.
        None if common.set.is_empty() => common
            .config
            .as_deref()
            .and_then(|path| load_config(path).ok())
            .and_then(|config| config.controller)
            .is_some_and(|controller| controller.is_an_agent()),
        None => false,
    }
}

/// Where `octopus-agents` is: beside the running executable.
pub fn agents_binary() -> Result<PathBuf, Error> {
    let exe = std::env::current_exe().context("cannot find the running octopus executable")?;
    Ok(exe.with_file_name(AGENTS_BINARY))
}

/// Replaces this process with `octopus-agents` and `args` (the arguments
/// after the program name); returns only the error when it cannot.
pub fn exec_agents_binary(args: impl IntoIterator<Item = OsString>) -> Error {
    use std::os::unix::process::CommandExt as _;
    let binary = match agents_binary() {
        Ok(binary) => binary,
        Err(error) => return error,
    };
    let error = std::process::Command::new(&binary).args(args).exec();
    Error::new(error).context(format!(
        "this command runs a trained agent, which is {AGENTS_BINARY}'s (it links libtorch), and {} cannot be \
         started; `scripts/setup.sh && cargo build --release -p octopus-agents` installs libtorch and builds it \
         beside octopus",
        binary.display()
    ))
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::Cli;

    #[test]
    fn the_commands_that_run_a_trained_agent_are_handed_off() {
        let scratch = tempfile::tempdir().unwrap();
        let agent_config = scratch.path().join("agent.toml");
        std::fs::write(&agent_config, "[controller]\nkind = \"agent\"\ncheckpoint = \"ck\"\n").unwrap();
        let rule_config = scratch.path().join("rule.toml");
        std::fs::write(&rule_config, "[controller]\nkind = \"rule-based\"\n").unwrap();
        let agent_calibration = scratch.path().join("agent-calibration.toml");
        std::fs::write(
            &agent_calibration,
            "model = \"m.toml\"\ncontroller = { kind = \"agent\", checkpoint = \"ck\" }\n[[parameter]]\n",
        )
        .unwrap();
        let rule_calibration = scratch.path().join("rule-calibration.toml");
        std::fs::write(&rule_calibration, "model = \"m.toml\"\n[[parameter]]\n").unwrap();
        let agent_config = agent_config.to_str().unwrap();
        let rule_config = rule_config.to_str().unwrap();
        let cases: &[(&[&str], bool)] = &[
            (&["train", "--agent", "bdq", "--episodes", "1", "--out", "x"], true),
            (&["eval", "--checkpoint", "ck"], true),
            (&["compare", "--bdq", "ck"], true),
            (&["run", "--controller", "bdq", "--checkpoint", "ck"], true),
            (&["run", "--controller", "ddqn-hvac", "--checkpoint", "ck"], true),
            (&["serve", "--controller", "agent", "--checkpoint", "ck", "--workdir", "w"], true),
            (&["run", "--config", agent_config], true),
            (&["run", "--config", agent_config, "--controller", "rule-based"], false),
            (&["run", "--config", agent_config, "--set", "dimming=1"], false),
            (&["run", "--config", rule_config], false),
            (&["run", "--config", "no-such-file.toml"], false),
            (&["run"], false),
            (&["run", "--controller", "setback"], false),
            (&["serve", "--workdir", "w"], false),
            (&["report", "r", "--template", "t", "--out", "o"], false),
            (&["calibrate", agent_calibration.to_str().unwrap(), "--out", "o"], true),
            (&["calibrate", rule_calibration.to_str().unwrap(), "--out", "o"], false),
            (&["calibrate", "no-such-file.toml", "--out", "o"], false),
        ];
        for (args, expected) in cases {
            let cli = Cli::try_parse_from(std::iter::once("octopus").chain(args.iter().copied()))
                .unwrap_or_else(|e| panic!("{args:?}: {e}"));
            assert_eq!(needs_agents(&cli.command), *expected, "{args:?}");
        }
    }
}
