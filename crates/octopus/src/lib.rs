//! The `octopus` command: one module per command, each parsing nothing
//! itself (that is `cli`) and handing plain runtime types to the library
//! crates: `octopus-env` (configuration, the one co-simulation every
//! command runs, the environment core) and `octopus-results` (the study's
//! report and statistics).
//!
//! This crate links no libtorch, so that `run`, `serve`, `calibrate` and
//! `report` start in milliseconds. The agent commands (`train`, `eval`,
//! `compare`, and `run`/`serve` with a trained agent) live in the
//! `octopus-agents` crate; the `octopus` binary hands them to the
//! `octopus-agents` binary ([`delegate`]).

pub mod calibrate;
pub mod cli;
pub mod delegate;
pub mod replay;
pub mod run;
pub mod serve;
pub mod study;

use anyhow::Result;

pub use cli::{Cli, Command};

/// Tracing to stderr as both binaries start it: `OCTOPUS_LOG` filters
/// (default `warn`), colours only on a terminal.
pub fn start_tracing() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("OCTOPUS_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
}

/// A command's exit: the error chain on stderr (`{:#}`) and a failure
/// status, or success.
pub fn exit_code(result: Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("octopus: error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

pub async fn run(cli: Cli) -> Result<()> {
    run_command(cli.command).await
}

/// Runs one command; the agent commands only through `octopus-agents`.
pub async fn run_command(command: Command) -> Result<()> {
    match command {
        Command::Run(args) => run::command(args).await,
        Command::Serve(args) => serve::command(args).await,
        Command::Replay(args) => replay::command(args).await,
        Command::Calibrate(args) => calibrate::command(args).await,
        Command::Report(args) => study::report(args),
        Command::Models(args) => study::models(args),
        Command::Select(args) => study::select(args),
        Command::Train(_) | Command::Eval(_) | Command::Compare(_) | Command::Export(_) | Command::Ensemble(_) => {
            anyhow::bail!(
                "train, eval, compare, export and ensemble use trained agents: they are octopus-agents' commands (it links libtorch)"
            )
        }
    }
}
