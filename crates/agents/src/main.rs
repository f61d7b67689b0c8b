//! `octopus-agents`: every `octopus` command, the agent commands included
//! (the `octopus` binary hands those here).

use clap::Parser;

#[tokio::main(flavor = "current_thread")]
async fn main() -> std::process::ExitCode {
    let cli = octopus::Cli::parse();
    octopus::start_tracing();
    octopus::exit_code(octopus_agents::run(cli).await)
}
