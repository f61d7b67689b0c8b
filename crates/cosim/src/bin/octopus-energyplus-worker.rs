//! One EnergyPlus run through its C API, for the Octopus that started this
//! process: the configuration comes as arguments, the exchanges through the
//! shared page on file descriptor 3 (`octopus_cosim::api::shared_page`);
//! EnergyPlus's messages go to the log file named. A process per run:
//! EnergyPlus 25.2 does not survive a second state in one process (see
//! `octopus_cosim::api`), and a crash of it ends this process only.

use std::process::ExitCode;

use octopus_cosim::api::inside::{self, Peer};
use octopus_cosim::api::shared_page::{Shared, Waited, Waiting, WORKER_FD};
use octopus_cosim::api::wire::WorkerConfig;
use octopus_cosim::api::Library;

/// The parent, through the shared page.
struct Parent {
    shared: Shared,
    waiting: Waiting,
    /// The parent when this process started: another one means it is gone.
    parent: libc::pid_t,
}

impl Peer for Parent {
    fn exchange(&mut self, time: f64, outputs: &[f64], inputs: &mut [f64]) -> Result<(), String> {
        self.shared.send_step(time, outputs);
        let parent = self.parent;
        // SAFETY: getppid cannot fail.
        let gone = || (unsafe { libc::getppid() } != parent).then_some("the parent is gone");
        match self.shared.wait_answer(self.waiting, inputs, gone) {
            Ok(true) => Ok(()),
            Ok(false) => Err("the parent stopped the run".into()),
            Err(Waited::GaveUp(why)) => Err(why.into()),
            Err(Waited::Timeout) => unreachable!("the worker waits without a deadline"),
        }
    }
}

fn main() -> ExitCode {
    let config = match WorkerConfig::from_args(std::env::args().skip(1)) {
        Ok(config) => config,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: {error}");
            return ExitCode::from(2);
        }
    };
    let library = match Library::load(&config.library) {
        Ok(library) => library,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: {error}");
            return ExitCode::from(2);
        }
    };
    let log = match std::fs::OpenOptions::new().create(true).append(true).open(&config.log) {
        Ok(log) => log,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: cannot open {}: {error}", config.log.display());
            return ExitCode::from(2);
        }
    };
    let shared = match Shared::open(WORKER_FD, config.outputs.len(), config.inputs.len()) {
        Ok(shared) => shared,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: no exchange page on descriptor {WORKER_FD}: {error}");
            return ExitCode::from(2);
        }
    };
    // SAFETY: getppid cannot fail.
    let mut parent = Parent { shared, waiting: config.waiting, parent: unsafe { libc::getppid() } };
    let ended = inside::run(&library, &config, &mut parent, log);
    if let Some(why) = &ended.stopped {
        eprintln!("octopus-energyplus-worker: stopped: {why}");
    }
    parent.shared.send_finished(ended.code, ended.stopped.is_none());
    let status = if ended.code == 0 && ended.stopped.is_none() { 0 } else { 1 };
    // Straight out: EnergyPlus's static destructors and the unmapping of its
    // 50 MB library took about 40 ms of every run's end, and there is nothing
    // left to flush (the log is written unbuffered, the last frame is sent).
    // SAFETY: ends the process at once.
    unsafe { libc::_exit(status) }
}
