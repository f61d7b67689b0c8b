//! What `octopus run` does when EnergyPlus stops answering or answers what
//! it cannot mean, over both transports: a stalled EnergyPlus or API worker
//! ends the run within its read timeout, an interrupt ends it at once, a
//! NaN is refused before any controller sees it, and nothing is left
//! running. These run the real binary and the real EnergyPlus.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::exit_within;

/// `octopus run` of the office's whole year into `dir`, with `extra` flags.
pub(crate) fn run(dir: &Path, extra: &[&str]) -> Child {
    let mut command = Command::new(env!("CARGO_BIN_EXE_octopus"));
    command.args(["run", "--period", "1/1-12/31", "--out", dir.to_str().unwrap()]).args(extra);
    // SIGINT as a terminal gives it: a test run started in the background
    // of a non-interactive shell (CI's, `nohup … &`) has SIGINT and SIGQUIT
    // ignored, and octopus, as any program, inherits that; the interrupt
    // test would then wait for a signal that was never going to arrive.
    // SAFETY: signal() is async-signal-safe, as pre_exec requires.
    unsafe {
        std::os::unix::process::CommandExt::pre_exec(&mut command, || {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    command.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("octopus starts")
}

/// The processes whose command line names `dir` (EnergyPlus, the worker).
pub(crate) fn running_in(dir: &Path) -> Vec<String> {
    let output = Command::new("pgrep").args(["-a", "-f", dir.to_str().unwrap()]).output().unwrap();
    String::from_utf8_lossy(&output.stdout).lines().map(str::to_owned).collect()
}

/// Waits until `name` runs in `dir`, then four seconds more, well into a
/// year's run period (EnergyPlus's sizing and warm-up take about one on a
/// quiet machine); its pid.
pub(crate) fn once_running(dir: &Path, name: &str) -> String {
    let started = Instant::now();
    loop {
        if let Some(line) = running_in(dir).into_iter().find(|line| line.contains(name)) {
            std::thread::sleep(Duration::from_secs(4));
            return line.split_whitespace().next().unwrap().to_owned();
        }
        assert!(started.elapsed() < Duration::from_secs(60), "no {name} in {} within 60 s", dir.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(pid: &str, signal: &str) {
    assert!(Command::new("kill").args([signal, pid]).status().unwrap().success(), "kill {signal} {pid}");
}

/// The process a stall stops for each transport: EnergyPlus itself over
/// BCVTB, the worker that runs it over the API.
const STALLED: [(&str, &str); 2] = [("bcvtb", "energyplus"), ("api", "octopus-energyplus-worker")];

#[test]
fn a_stalled_energyplus_or_worker_ends_the_run_within_the_read_timeout_and_is_killed() {
    for (transport, process) in STALLED {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path().join("stalled");
        let mut octopus = run(
            &dir,
            &["--transport", transport, "--read-timeout", "5", "--first-message-timeout", "5", "--pin", "off"],
        );
        let pid = once_running(&dir, process);
        signal(&pid, "-STOP");
        let (status, took, stderr) = exit_within(&mut octopus, Duration::from_secs(30));
        assert!(!status.success(), "{transport}: {stderr}");
        assert!(took < Duration::from_secs(7), "{transport}: the stall ended the run after {took:?}");
        assert!(stderr.contains("no message from EnergyPlus within 5s"), "{transport}: {stderr}");
        assert!(stderr.contains("at exchange ") && stderr.contains("(t = "), "{transport}: names where: {stderr}");
        let left = running_in(&dir);
        assert!(left.is_empty(), "{transport}: left running: {left:?}");
    }
}

#[test]
fn an_interrupt_during_a_stalled_step_ends_octopus_at_once_and_leaves_nothing_running() {
    for (transport, process) in STALLED {
        for interrupt in ["-INT", "-TERM"] {
            let scratch = tempfile::tempdir().unwrap();
            let dir = scratch.path().join("interrupted");
            let mut octopus = run(&dir, &["--transport", transport, "--pin", "off"]);
            let pid = once_running(&dir, process);
            signal(&pid, "-STOP");
            signal(&octopus.id().to_string(), interrupt);
            let (status, took, _) = exit_within(&mut octopus, Duration::from_secs(30));
            assert!(!status.success(), "{transport} {interrupt}");
            assert!(took < Duration::from_secs(2), "{transport} {interrupt}: octopus ended after {took:?}");
            // The stopped child goes with its parent (its death signal is SIGKILL, which a stop does not hold up).
            let started = Instant::now();
            while !running_in(&dir).is_empty() && started.elapsed() < Duration::from_secs(2) {
                std::thread::sleep(Duration::from_millis(10));
            }
            let left = running_in(&dir);
            assert!(left.is_empty(), "{transport} {interrupt}: left running: {left:?}");
        }
    }
}

#[test]
fn transport_auto_chooses_the_api_where_the_energyplus_found_ships_it() {
    let scratch = tempfile::tempdir().unwrap();
    for (choice, expected) in [("auto", "api"), ("bcvtb", "bcvtb"), ("api", "api")] {
        let dir = scratch.path().join(choice);
        let output = Command::new(env!("CARGO_BIN_EXE_octopus"))
            .args(["run", "--period", "1/9-1/9", "--json", "--transport", choice, "--out", dir.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(output.status.success(), "{choice}: {}", String::from_utf8_lossy(&output.stderr));
        let stdout = String::from_utf8_lossy(&output.stdout);
        let json: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
        assert_eq!(json["timing"]["transport"], expected, "--transport {choice}");
        assert_eq!(json["steps"], 96, "--transport {choice}");
    }
}

#[test]
fn a_nan_output_through_the_api_ends_the_run_naming_the_output_as_bcvtb_does() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path().join("nan");
    // The worker's test fault: NaN as the first output (the outdoor
    // temperature) at exchange 40. BCVTB's side of it is tests/sessions.rs.
    let output = Command::new(env!("CARGO_BIN_EXE_octopus"))
        .args(["run", "--period", "1/9-1/9", "--transport", "api", "--out", dir.to_str().unwrap()])
        .env("OCTOPUS_INJECT_FAULT", "nan@40")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains(
            "at exchange 40 (t = 36000 s): EnergyPlus sent NaN for Site Outdoor Air Drybulb Temperature of \
             Environment; a controller is never given a non-finite value"
        ),
        "{stderr}"
    );
    assert!(running_in(&dir).is_empty());
}
