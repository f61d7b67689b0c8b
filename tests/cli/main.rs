//! The `octopus` binary as a person runs it (the agent commands' tests are
//! under tests/agents, in octopus-agents).

mod epjson;
mod kpis;
mod model_errors;
mod models;
mod pinning;
mod serve;
mod stalls;
mod templates;
mod traces;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The checkout.
pub(crate) fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `octopus run --json` of `model` (a description, or a bundled model's
/// name) over one winter day (9 January) on `transport`, into `out`.
pub(crate) fn run_one_day(model: &Path, transport: &str, out: &Path) -> Output {
    run_one_day_with(model, transport, out, &[])
}

/// [`run_one_day`] with more of `run`'s arguments (`--set …`).
pub(crate) fn run_one_day_with(model: &Path, transport: &str, out: &Path, more: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_octopus"))
        .args(["run", "--period", "1/9-1/9", "--json", "--transport", transport, "--model"])
        .arg(model)
        .arg("--out")
        .arg(out)
        .args(more)
        .output()
        .expect("octopus runs")
}

/// The last line of a command's stdout as JSON (its `--json` line), once
/// it is seen to have succeeded; its stderr in the failure otherwise.
pub(crate) fn last_json(output: &Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{}\n{stdout}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_str(stdout.lines().last().expect("a JSON line")).expect("one JSON value")
}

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
