//! `--pin on` as the operating system sees it: the CPUs that EnergyPlus
//! (or the API's worker) and the session's thread may run on, read from
//! `/proc` while a run goes on.

use std::process::Child;

use crate::stalls::{once_running, run};

/// `Cpus_allowed_list` of the task at `/proc/PID[/task/TID]`.
fn allowed(task: &str) -> String {
    let status = std::fs::read_to_string(format!("/proc/{task}/status")).unwrap();
    status.lines().find_map(|line| line.strip_prefix("Cpus_allowed_list:")).unwrap().trim().to_owned()
}

/// The CPU sets of every thread of `process`.
fn threads(process: &Child) -> Vec<String> {
    let tasks = std::fs::read_dir(format!("/proc/{}/task", process.id())).unwrap();
    tasks
        .map(|task| allowed(&format!("{}/task/{}", process.id(), task.unwrap().file_name().to_string_lossy())))
        .collect()
}

fn cpus() -> usize {
    std::thread::available_parallelism().unwrap().get()
}

#[test]
fn pin_on_puts_energyplus_on_the_last_cpu_and_a_run_through_the_api_its_session_on_another() {
    if cpus() < 2 {
        panic!("this test needs two CPUs to tell them apart; the machine has {}", cpus());
    }
    let last = (cpus() - 1).to_string();
    // (transport, the process that simulates, where the session's thread goes)
    for (transport, process, session_apart) in
        [("api", "octopus-energyplus-worker", true), ("bcvtb", "energyplus", false)]
    {
        let scratch = tempfile::tempdir().unwrap();
        let dir = scratch.path().join(transport);
        let mut octopus = run(&dir, &["--transport", transport, "--pin", "on"]);
        let pid = once_running(&dir, process);
        let simulating = allowed(&pid);
        let sessions = threads(&octopus);
        octopus.kill().unwrap();
        octopus.wait().unwrap();
        assert_eq!(simulating, last, "{transport}: {process} runs on the pinned CPU");
        let single: Vec<&String> = sessions.iter().filter(|cpus| !cpus.contains([',', '-'])).collect();
        if session_apart {
            assert!(
                single.iter().any(|cpus| **cpus != last),
                "{transport}: a thread of its own beside EnergyPlus's CPU: {sessions:?}"
            );
        } else {
            assert!(
                single.iter().any(|cpus| **cpus == last),
                "{transport}: the session shares EnergyPlus's CPU: {sessions:?}"
            );
        }
    }
    // And unpinned, EnergyPlus may run anywhere.
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path().join("off");
    let mut octopus = run(&dir, &["--transport", "api", "--pin", "off"]);
    let pid = once_running(&dir, "octopus-energyplus-worker");
    let simulating = allowed(&pid);
    octopus.kill().unwrap();
    octopus.wait().unwrap();
    assert_ne!(simulating, last, "--pin off leaves the worker all the CPUs");
}
