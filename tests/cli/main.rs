//! The `octopus` binary as a person runs it (the agent commands' tests are
//! under tests/agents, in octopus-agents).

mod epjson;
mod model_errors;
mod models;
mod pinning;
mod serve;
mod stalls;
mod templates;
mod traces;

use std::io::Read;
use std::process::Child;
use std::time::{Duration, Instant};

/// Waits for `child` to exit, at most `limit`: its status, how long it took
/// and what it printed on stderr.
pub(crate) fn exit_within(child: &mut Child, limit: Duration) -> (std::process::ExitStatus, Duration, String) {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
            return (status, started.elapsed(), stderr);
        }
        if started.elapsed() > limit {
            child.kill().unwrap();
            panic!("octopus did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}
