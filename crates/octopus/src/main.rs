use clap::Parser;
use tracing_subscriber::EnvFilter;

#[tokio::main(flavor = "current_thread")]
async fn main() -> std::process::ExitCode {
    let cli = octopus::Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_env("OCTOPUS_LOG").unwrap_or_else(|_| EnvFilter::new("warn")))
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let result = if octopus::handoff::needs_agents(&cli.command) {
        Err(octopus::handoff::exec_agents_binary(std::env::args_os().skip(1)))
    } else {
        octopus::run(cli).await
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("octopus: error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
