use clap::Parser;

#[tokio::main(flavor = "current_thread")]
async fn main() -> std::process::ExitCode {
    let cli = octopus::Cli::parse();
    octopus::start_tracing();
    // Before anything starts: an agent command becomes octopus-agents.
    if octopus::delegate::needs_agents(&cli.command) {
        return octopus::exit_code(Err(octopus::delegate::exec_agents_binary(std::env::args_os().skip(1))));
    }
    octopus::exit_code(octopus::run(cli).await)
}
