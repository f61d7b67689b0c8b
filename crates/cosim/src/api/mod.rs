//! The other transport: EnergyPlus through its C API (`libenergyplusapi`,
//! opened at run time: nothing linked at build time, and an EnergyPlus
//! without the library still runs over BCVTB), in a worker process of its
//! own, `octopus-energyplus-worker`, one per run.
//!
//! Why a process, not a thread of this one: EnergyPlus 25.2 keeps
//! references into a run's state after the state is deleted. Measured in
//! one process: a second run read the first run's freed memory (with
//! glibc's `perturb` filling freed memory, its zone loads came out NaN), and
//! the third to fifth run crashed in `SolarShading::WindowShadingManager`;
//! `stateReset` instead corrupted the heap at the third. A fresh process
//! per run has a fresh heap, and a crash of EnergyPlus ends the worker, not
//! the training run: the episode is retried as a BCVTB one is. Each step
//! is handed over in shared memory ([`shared_page`]).
//!
//! - [`library`] loads the API; [`inside`] is the worker's side (the
//!   callbacks, and the values as ExternalInterface would send them);
//!   [`wire`] the worker's configuration; [`shared_page`] the exchange.

pub mod inside;
pub mod library;
pub mod shared_page;
pub mod wire;

use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use octopus_bcvtb::config::Input;
use octopus_control::{Controller, SessionEnd, Step};
use octopus_idf::Reporting;

pub use library::{ApiError, Library};
pub use shared_page::Waiting;
use shared_page::{FromWorker, Shared, Waited};
use wire::WorkerConfig;

use crate::energyplus::{count_warnings, severe_and_fatal, RunError, RunReport};
use crate::session::{check_inputs, SessionError, SessionErrorKind, SessionOptions, SessionSpec, SessionSummary};

/// The library's file name beside the `energyplus` binary.
#[cfg(target_os = "macos")]
pub const LIBRARY_NAME: &str = "libenergyplusapi.dylib";
#[cfg(not(target_os = "macos"))]
pub const LIBRARY_NAME: &str = "libenergyplusapi.so";

/// The worker binary's name (built with this crate).
pub const WORKER_NAME: &str = "octopus-energyplus-worker";

/// The API library beside an EnergyPlus binary (the canmet wheel and the
/// NREL installers put it there), if there is one.
pub fn library_beside(binary: &Path) -> Option<PathBuf> {
    let binary = binary.canonicalize().ok()?;
    Some(binary.parent()?.join(LIBRARY_NAME)).filter(|path| path.is_file())
}

/// One run through the API.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiPlan {
    /// The worker binary.
    pub worker: PathBuf,
    pub library: PathBuf,
    /// The API copy of the model (`octopus_idf::Interface::Api`), written
    /// into the run directory as `in.idf`.
    pub idf: String,
    pub weather: PathBuf,
    /// The run's output folder (new or empty).
    pub dir: PathBuf,
    /// What is exchanged, in wire order: the inputs name schedules.
    pub spec: SessionSpec,
    /// How EnergyPlus keeps each output between reports, in `spec.outputs` order.
    pub reporting: Vec<Reporting>,
    /// Patience for the first exchange (sizing and warm-up come first) and each later one.
    pub session: SessionOptions,
    /// A fault to inject, for the tests of what a failure leaves behind.
    pub fault: Option<Fault>,
    /// How each end waits for the other.
    pub waiting: Waiting,
    /// The CPU the worker is kept on; None: the spawning thread's.
    pub worker_cpu: Option<usize>,
}

/// A failure on purpose, at an exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// `abort()` inside EnergyPlus's call stack, as a crash of EnergyPlus would.
    Abort { at_exchange: u64 },
    /// NaN as the first output, as a broken model's variable would report.
    NonFinite { at_exchange: u64 },
}

/// How long a worker may take to exit once its run ended or was stopped.
const EXIT_TIMEOUT: Duration = Duration::from_secs(30);

/// How long a worker told to stop may take to finish its step and exit
/// before it is killed: a run that failed has nothing left to save.
const STOP_TIMEOUT: Duration = Duration::from_secs(1);

/// Runs EnergyPlus on `plan` in a worker process with `controller`
/// deciding, to the end of the run period. Blocks. The worker inherits this
/// thread's CPUs (pin the thread to pin both) unless `plan.worker_cpu` says
/// where it goes.
pub fn run_through_api(plan: &ApiPlan, controller: &mut (dyn Controller + '_)) -> Result<RunReport, RunError> {
    let io = |what: &'static str, path: &Path| {
        let path = path.to_owned();
        move |source| RunError::Io { what, path, source }
    };
    controller.start(&plan.spec.layout()).map_err(RunError::Controller)?;
    let weather = plan.weather.canonicalize().map_err(io("cannot find the weather file", &plan.weather))?;
    std::fs::create_dir_all(&plan.dir).map_err(io("cannot create run directory", &plan.dir))?;
    let dir = plan.dir.canonicalize().map_err(io("cannot resolve run directory", &plan.dir))?;
    if std::fs::read_dir(&dir).map_err(io("cannot list run directory", &dir))?.next().is_some() {
        return Err(RunError::DirectoryNotEmpty(dir));
    }
    let idf = dir.join("in.idf");
    std::fs::write(&idf, &plan.idf).map_err(io("cannot write", &idf))?;
    let log_path = dir.join("energyplus.log");
    let log = std::fs::File::create(&log_path).map_err(io("cannot create", &log_path))?;

    let mut energyplus_args =
        vec!["--weather".to_owned(), path_arg(&weather), "--output-directory".into(), path_arg(&dir)];
    if let Some(idd) = plan.library.parent().map(|d| d.join("Energy+.idd")).filter(|p| p.is_file()) {
        energyplus_args.extend(["--idd".into(), path_arg(&idd)]);
    }
    // No --expandobjects: EnergyPlus would look for ExpandObjects beside
    // the running executable, the worker; a model with HVACTemplate
    // objects arrives expanded (`energyplus::expand_objects`).
    energyplus_args.push(path_arg(&idf));
    let inputs = plan
        .spec
        .inputs
        .iter()
        .map(|input| match &input.input {
            Input::Schedule(name) => Ok(name.clone()),
            Input::Variable(name) => Err(RunError::VariableNeedsBcvtb(name.clone())),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let config = WorkerConfig {
        library: plan.library.clone(),
        log: log_path.clone(),
        energyplus_args,
        outputs: plan
            .spec
            .outputs
            .iter()
            .zip(&plan.reporting)
            .map(|(output, reporting)| (output.key.clone(), output.name.clone(), *reporting))
            .collect(),
        inputs,
        abort_at: match plan.fault {
            Some(Fault::Abort { at_exchange }) => Some(at_exchange),
            _ => None,
        },
        nan_at: match plan.fault {
            Some(Fault::NonFinite { at_exchange }) => Some(at_exchange),
            _ => None,
        },
        waiting: plan.waiting,
    };
    let (shared, shared_fd) = Shared::create(plan.spec.outputs.len(), plan.spec.inputs.len())
        .map_err(|source| RunError::Io { what: "cannot share memory with the worker", path: dir.clone(), source })?;

    let mut command = Command::new(&plan.worker);
    command.args(config.to_args()).current_dir(&dir).stdin(Stdio::null()).stdout(Stdio::null()).stderr(log);
    command.env_remove("OCTOPUS_INJECT_FAULT");
    crate::energyplus::end_with_parent(&mut command);
    hand_over(&mut command, shared_fd.as_raw_fd(), plan.worker_cpu);
    tracing::info!(worker = %plan.worker.display(), library = %plan.library.display(), dir = %dir.display(), waiting = plan.waiting.name(), "running EnergyPlus through its API");
    let started = Instant::now();
    let mut child =
        command.spawn().map_err(|source| RunError::Io { what: "cannot start", path: plan.worker.clone(), source })?;
    drop(shared_fd);
    let mut worker = Worker { shared, child: &mut child, waiting: plan.waiting, outputs: Vec::new() };
    let mut loop_state = Loop::new(plan);
    let outcome = loop_state.exchange_until_end(&mut worker, controller, &plan.session);
    let summary = loop_state.summary(started);
    let until_connected = loop_state.first.map(|at| at - started).unwrap_or_default();
    let fail = |kind| SessionError { exchange: loop_state.exchanges, time: loop_state.time, kind };
    match outcome {
        Ok(Finish { code, clean }) => {
            // A clean end is one the worker's exit status can only repeat:
            // its process is left to exit (EnergyPlus's memory takes ~20 ms
            // to unmap) and reaped on a thread of its own, while the caller
            // goes on.
            let done = code == 0 && clean && summary.exchanges > 0;
            let status = if done { None } else { wait_or_kill(&mut child) };
            let ended = Instant::now();
            match (code, status) {
                _ if done => {
                    std::thread::spawn(move || child.wait());
                    controller.finish(SessionEnd::Finished);
                    Ok(RunReport {
                        summary,
                        warnings: count_warnings(&dir),
                        dir,
                        wall: started.elapsed(),
                        until_connected,
                        after_session: ended.duration_since(loop_state.last.unwrap_or(ended)),
                        handoff: plan.waiting.name(),
                    })
                }
                (0, _) if summary.exchanges == 0 => {
                    controller.finish(SessionEnd::Failed);
                    Err(RunError::NoExchange { errors: severe_and_fatal(&dir) })
                }
                (code, status) => {
                    controller.finish(SessionEnd::Failed);
                    Err(RunError::EnergyPlusFailed { code, status, errors: severe_and_fatal(&dir) })
                }
            }
        }
        Err(Ended::WorkerGone(reason)) => {
            let status = wait_or_kill(&mut child);
            controller.finish(SessionEnd::Failed);
            Err(RunError::WorkerDied { status, reason, errors: severe_and_fatal(&dir) })
        }
        Err(Ended::Session(kind)) => {
            // A stalled worker cannot hear a stop, and a cancelled run has
            // no time to wait for one: the worker is killed at once.
            // Otherwise (the controller failed, an output was not a number)
            // the run is stopped (EnergyPlus finishes its current step),
            // and killed if it does not end soon.
            let status = if matches!(kind, SessionErrorKind::Timeout(_) | SessionErrorKind::Cancelled) {
                kill(&mut child)
            } else {
                worker.stop();
                wait_or_kill_after(&mut child, STOP_TIMEOUT)
            };
            controller.finish(SessionEnd::Failed);
            Err(RunError::Session { source: fail(kind), status, errors: severe_and_fatal(&dir) })
        }
    }
}

fn path_arg(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

/// Waits for the worker, killing it past [`EXIT_TIMEOUT`].
fn wait_or_kill(child: &mut Child) -> Option<ExitStatus> {
    wait_or_kill_after(child, EXIT_TIMEOUT)
}

fn wait_or_kill_after(child: &mut Child, patience: Duration) -> Option<ExitStatus> {
    let deadline = Instant::now() + patience;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Some(status),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(1)),
            _ => return kill(child),
        }
    }
}

fn kill(child: &mut Child) -> Option<ExitStatus> {
    let _ = child.kill();
    child.wait().ok()
}

/// What a worker needs of the command that starts it: the shared page as
/// its [`shared_page::WORKER_FD`], and a CPU of its own if `cpu` names one.
pub fn hand_over(command: &mut Command, shared: std::os::fd::RawFd, cpu: Option<usize>) {
    use std::os::unix::process::CommandExt;
    // SAFETY: dup2 and sched_setaffinity are async-signal-safe and allocate
    // nothing; the descriptor stays open in the parent until the spawn returns.
    unsafe {
        command.pre_exec(move || {
            // dup2 onto itself would keep close-on-exec set.
            let moved = if shared == shared_page::WORKER_FD {
                libc::fcntl(shared, libc::F_SETFD, 0)
            } else {
                libc::dup2(shared, shared_page::WORKER_FD)
            };
            if moved < 0 {
                return Err(std::io::Error::last_os_error());
            }
            if let Some(cpu) = cpu {
                let _ = crate::affinity::pin_current_thread(cpu);
            }
            Ok(())
        });
    }
}

/// The parent's end of the exchange, and the worker's process.
struct Worker<'c> {
    shared: Shared,
    child: &'c mut Child,
    waiting: Waiting,
    outputs: Vec<f64>,
}

/// The worker's last word: `energyplus()`'s code, and whether nothing
/// stopped the run.
struct Finish {
    code: i32,
    clean: bool,
}

/// Why the exchange loop ended early.
enum Ended {
    /// The worker exited without finishing (a crash of EnergyPlus).
    WorkerGone(String),
    Session(SessionErrorKind),
}

impl Worker<'_> {
    /// The next frame, within `wait`, unless `cancelled` says to stop first.
    fn next(&mut self, wait: Duration, cancelled: &dyn Fn() -> bool) -> Result<FromWorker, Ended> {
        let child = &mut *self.child;
        let mut was_cancelled = false;
        let gone = || {
            if cancelled() {
                was_cancelled = true;
                return Some("the run was cancelled".to_owned());
            }
            match child.try_wait() {
                Ok(Some(status)) => Some(format!("it exited ({status})")),
                Ok(None) => None,
                Err(error) => Some(format!("cannot tell whether it runs: {error}")),
            }
        };
        let waited = self.shared.wait_frame(self.waiting, Instant::now() + wait, gone);
        if was_cancelled {
            return Err(Ended::Session(SessionErrorKind::Cancelled));
        }
        match waited {
            Ok(frame) => {
                if let FromWorker::Step { .. } = frame {
                    self.shared.outputs(&mut self.outputs);
                }
                Ok(frame)
            }
            Err(Waited::Timeout) => Err(Ended::Session(SessionErrorKind::Timeout(wait))),
            Err(Waited::GaveUp(why)) => Err(Ended::WorkerGone(why)),
        }
    }

    fn answer(&mut self, inputs: &[f64]) {
        self.shared.answer(Some(inputs));
    }

    fn stop(&mut self) {
        self.shared.answer(None);
    }
}

/// The exchange loop's counters and clock.
struct Loop<'a> {
    plan: &'a ApiPlan,
    inputs: Vec<f64>,
    warned: Vec<bool>,
    exchanges: u64,
    steps: u64,
    clamped: u64,
    time: Option<f64>,
    first: Option<Instant>,
    last: Option<Instant>,
}

impl<'a> Loop<'a> {
    fn new(plan: &'a ApiPlan) -> Loop<'a> {
        let inputs = plan.spec.inputs.len();
        Loop {
            plan,
            inputs: vec![0.0; inputs],
            warned: vec![false; inputs],
            exchanges: 0,
            steps: 0,
            clamped: 0,
            time: None,
            first: None,
            last: None,
        }
    }

    /// Answers the worker's steps until it says it finished; its code.
    fn exchange_until_end(
        &mut self,
        worker: &mut Worker,
        controller: &mut (dyn Controller + '_),
        options: &SessionOptions,
    ) -> Result<Finish, Ended> {
        loop {
            let wait = if self.exchanges == 0 { options.first_message_timeout } else { options.read_timeout };
            let time = match worker.next(wait, &|| controller.cancelled())? {
                FromWorker::Finished { code, clean } => return Ok(Finish { code, clean }),
                FromWorker::Step { time } => time,
            };
            self.first.get_or_insert_with(Instant::now);
            self.time = Some(time);
            if let Some((index, &value)) = worker.outputs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                let output = &self.plan.spec.outputs[index];
                return Err(Ended::Session(SessionErrorKind::NonFiniteOutput {
                    output: format!("{} of {}", output.name, output.key),
                    value: value.to_string(),
                }));
            }
            let step = Step { time, index: self.exchanges, outputs: &worker.outputs };
            controller.decide(&step, &mut self.inputs).map_err(|e| Ended::Session(SessionErrorKind::Controller(e)))?;
            self.clamped +=
                check_inputs(&mut self.inputs, &self.plan.spec.inputs, &mut self.warned).map_err(Ended::Session)?;
            worker.answer(&self.inputs);
            self.exchanges += 1;
            if time > 0.0 {
                self.steps += 1;
            }
            self.last = Some(Instant::now());
        }
    }

    fn summary(&self, started: Instant) -> SessionSummary {
        SessionSummary {
            exchanges: self.exchanges,
            steps: self.steps,
            last_time: self.time.unwrap_or(0.0),
            clamped: self.clamped,
            wall: self.last.map(|at| at.duration_since(self.first.unwrap_or(started))).unwrap_or(Duration::ZERO),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_no_library_where_there_is_none() {
        let dir = tempfile::tempdir().unwrap();
        let binary = dir.path().join("energyplus");
        std::fs::write(&binary, "").unwrap();
        assert_eq!(library_beside(&binary), None);
        std::fs::write(dir.path().join(LIBRARY_NAME), "").unwrap();
        assert_eq!(library_beside(&binary), Some(dir.path().canonicalize().unwrap().join(LIBRARY_NAME)));
    }

    #[test]
    fn a_file_that_is_not_the_library_is_a_load_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join(LIBRARY_NAME);
        std::fs::write(&fake, "not a shared object").unwrap();
        let error = Library::load(&fake).err().expect("not loadable");
        assert!(matches!(error, ApiError::Load { .. }), "{error}");
        assert!(error.to_string().contains(LIBRARY_NAME), "{error}");
    }
}
