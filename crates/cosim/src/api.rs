//! EnergyPlus in this process, through its C API (`libenergyplusapi`),
//! loaded at run time: nothing is linked at build time, and an EnergyPlus
//! without the library still runs over BCVTB.
//!
//! `energyplus(state, argv)` blocks for the whole run and calls back from
//! inside each time step. The controller runs in that callback, on the
//! thread that runs EnergyPlus, so a step costs a function call: no socket,
//! no wake-up of another thread. Each run has a thread of its own (with its
//! own state, created and deleted around it), and the callbacks, which carry
//! no user pointer, find their run through a thread-local: runs on several
//! threads at once share nothing.
//!
//! What the controller sees is what an ExternalInterface exchange sends
//! (EnergyPlus's `ExternalInterface.cc`, `SimulationManager.cc`):
//! - an exchange at the start of every zone time step of the run period,
//!   after warm-up, and one more after its last step; the values set apply
//!   from that step on ("Schedule Value" actuators on the `Schedule:Constant`s
//!   that replace the `ExternalInterface:Schedule`s);
//! - time stamps 0, Δt, 2Δt, …;
//! - at the first exchange each variable's live value; after it, the value
//!   the output processor kept over the zone time step that just ended:
//!   variables of the system (HVAC) time step are rebuilt here from each
//!   system step, summed or weighted by its share of the zone step, as
//!   EnergyPlus keeps them.

use std::cell::Cell;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::io::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::ptr::NonNull;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use octopus_bcvtb::config::Input;
use octopus_control::{Controller, SessionEnd, Step};
use octopus_idf::Reporting;

use crate::energyplus::{count_warnings, severe_and_fatal, RunError, RunReport};
use crate::session::{SessionError, SessionErrorKind, SessionSpec, SessionSummary};

/// The library's file name beside the `energyplus` binary.
#[cfg(target_os = "macos")]
pub const LIBRARY_NAME: &str = "libenergyplusapi.dylib";
#[cfg(not(target_os = "macos"))]
pub const LIBRARY_NAME: &str = "libenergyplusapi.so";

type State = *mut c_void;
type Callback = extern "C" fn(State);

/// The functions of the API this transport calls (`api/runtime.h`,
/// `api/datatransfer.h`, `api/state.h`).
struct Functions {
    state_new: unsafe extern "C" fn() -> State,
    state_delete: unsafe extern "C" fn(State),
    energyplus: unsafe extern "C" fn(State, c_int, *const *const c_char) -> c_int,
    set_console_output: unsafe extern "C" fn(State, c_int),
    on_stdout: unsafe extern "C" fn(State, extern "C" fn(*const c_char)),
    on_begin_zone_step: unsafe extern "C" fn(State, Callback),
    on_end_system_step: unsafe extern "C" fn(State, Callback),
    on_end_zone_step: unsafe extern "C" fn(State, Callback),
    stop: unsafe extern "C" fn(State),
    data_ready: unsafe extern "C" fn(State) -> c_int,
    variable_handle: unsafe extern "C" fn(State, *const c_char, *const c_char) -> c_int,
    variable_value: unsafe extern "C" fn(State, c_int) -> f64,
    actuator_handle: unsafe extern "C" fn(State, *const c_char, *const c_char, *const c_char) -> c_int,
    set_actuator: unsafe extern "C" fn(State, c_int, f64),
    warmup: unsafe extern "C" fn(State) -> c_int,
    kind_of_sim: unsafe extern "C" fn(State) -> c_int,
    system_step_h: unsafe extern "C" fn(State) -> f64,
    zone_step_h: unsafe extern "C" fn(State) -> f64,
}

/// `Constant::KindOfSim::RunPeriodWeather`: the weather-file run period,
/// the only kind of environment ExternalInterface exchanges in.
const RUN_PERIOD_WEATHER: c_int = 3;

/// A loaded `libenergyplusapi`.
pub struct Library {
    functions: Functions,
    pub path: PathBuf,
    // Kept last: the functions point into it.
    _library: libloading::Library,
}

/// Why EnergyPlus cannot run in process.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    #[error("cannot load {}", path.display())]
    Load {
        path: PathBuf,
        #[source]
        source: libloading::Error,
    },
    #[error("{} lacks the API function {name}", path.display())]
    Missing {
        path: PathBuf,
        name: &'static str,
        #[source]
        source: libloading::Error,
    },
}

/// The API library beside an EnergyPlus binary (the canmet wheel and the
/// NREL installers put it there), if there is one.
pub fn library_beside(binary: &Path) -> Option<PathBuf> {
    let binary = binary.canonicalize().ok()?;
    Some(binary.parent()?.join(LIBRARY_NAME)).filter(|path| path.is_file())
}

impl Library {
    /// Loads the library at `path`, once a process: later calls share it.
    pub fn load(path: &Path) -> Result<Arc<Library>, ApiError> {
        static LOADED: OnceLock<Mutex<Vec<Arc<Library>>>> = OnceLock::new();
        let mut loaded = LOADED.get_or_init(Default::default).lock().unwrap_or_else(|p| p.into_inner());
        if let Some(library) = loaded.iter().find(|l| l.path == path) {
            return Ok(library.clone());
        }
        let library = Arc::new(Library::open(path)?);
        loaded.push(library.clone());
        Ok(library)
    }

    fn open(path: &Path) -> Result<Library, ApiError> {
        // SAFETY: loading runs the library's static initialisers; EnergyPlus's
        // touch nothing of ours.
        let library = unsafe { libloading::Library::new(path) }
            .map_err(|source| ApiError::Load { path: path.to_owned(), source })?;
        macro_rules! symbol {
            ($name:literal) => {
                // SAFETY: the type is the one the API's C header declares.
                *unsafe { library.get(concat!($name, "\0").as_bytes()) }.map_err(|source| ApiError::Missing {
                    path: path.to_owned(),
                    name: $name,
                    source,
                })?
            };
        }
        let functions = Functions {
            state_new: symbol!("stateNew"),
            state_delete: symbol!("stateDelete"),
            energyplus: symbol!("energyplus"),
            set_console_output: symbol!("setConsoleOutputState"),
            on_stdout: symbol!("registerStdOutCallback"),
            on_begin_zone_step: symbol!("callbackBeginZoneTimestepBeforeSetCurrentWeather"),
            on_end_system_step: symbol!("callbackEndOfSystemTimeStepAfterHVACReporting"),
            on_end_zone_step: symbol!("callbackEndOfZoneTimeStepAfterZoneReporting"),
            stop: symbol!("stopSimulation"),
            data_ready: symbol!("apiDataFullyReady"),
            variable_handle: symbol!("getVariableHandle"),
            variable_value: symbol!("getVariableValue"),
            actuator_handle: symbol!("getActuatorHandle"),
            set_actuator: symbol!("setActuatorValue"),
            warmup: symbol!("warmupFlag"),
            kind_of_sim: symbol!("kindOfSim"),
            system_step_h: symbol!("systemTimeStep"),
            zone_step_h: symbol!("zoneTimeStep"),
        };
        Ok(Library { functions, path: path.to_owned(), _library: library })
    }
}

/// One in-process run.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiPlan {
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
    /// Run EnergyPlus's thread on this CPU.
    pub cpu: Option<usize>,
    /// A fault to inject, for the tests of what a failure leaves behind.
    pub fault: Option<Fault>,
}

/// A failure on purpose, at an exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// `abort()` inside EnergyPlus's call stack, as a crash of EnergyPlus
    /// would end the process.
    Abort { at_exchange: u64 },
}

/// EnergyPlus's own stack needs more than a Rust thread's default 2 MiB.
const STACK_BYTES: usize = 64 << 20;

/// Runs EnergyPlus on `plan` in this process with `controller` deciding,
/// to the end of the run period. Blocks; call it from a thread that may.
pub fn run_in_process(
    library: &Library,
    plan: &ApiPlan,
    controller: &mut (dyn Controller + '_),
) -> Result<RunReport, RunError> {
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
    let mut args = vec!["energyplus".to_owned(), "--weather".into(), path_arg(&weather)];
    args.extend(["--output-directory".into(), path_arg(&dir)]);
    if let Some(idd) = library.path.parent().map(|d| d.join("Energy+.idd")).filter(|p| p.is_file()) {
        args.extend(["--idd".into(), path_arg(&idd)]);
    }
    if plan.idf.to_ascii_lowercase().contains("hvactemplate:") {
        args.push("--expandobjects".into());
    }
    args.push(path_arg(&idf));
    let args: Vec<CString> =
        args.into_iter().map(|a| CString::new(a).expect("paths and flags hold no NUL")).collect();

    let started = Instant::now();
    let mut exchange = Exchange::new(library, plan, controller, log);
    tracing::info!(library = %library.path.display(), dir = %dir.display(), "running EnergyPlus in process");
    let code = std::thread::scope(|scope| {
        std::thread::Builder::new()
            .name("energyplus".into())
            .stack_size(STACK_BYTES)
            .spawn_scoped(scope, || {
                if let Some(cpu) = plan.cpu {
                    if let Err(error) = crate::affinity::pin_current_thread(cpu) {
                        tracing::warn!(cpu, %error, "cannot pin EnergyPlus's thread");
                    }
                }
                exchange.run(&args)
            })
            .map_err(io("cannot start a thread for EnergyPlus in", &dir))?
            .join()
            .map_err(|_| RunError::EnergyPlusPanicked)
    })?;
    let ended = Instant::now();
    let failure = exchange.failure.take();
    let summary = exchange.summary(started);
    let until_connected = exchange.first_exchange.map(|at| at - started).unwrap_or_default();
    let controller = exchange.controller;
    match (code, failure) {
        (_, Some(source)) => {
            controller.finish(SessionEnd::Failed);
            Err(RunError::Session { source, status: None, errors: severe_and_fatal(&dir) })
        }
        (0, None) if summary.exchanges == 0 => {
            controller.finish(SessionEnd::Failed);
            Err(RunError::NoExchange { errors: severe_and_fatal(&dir) })
        }
        (0, None) => {
            controller.finish(SessionEnd::Finished);
            let after_session = ended.duration_since(exchange.last_exchange.unwrap_or(ended));
            Ok(RunReport {
                summary,
                warnings: count_warnings(&dir),
                dir,
                wall: started.elapsed(),
                until_connected,
                after_session,
            })
        }
        (code, None) => {
            controller.finish(SessionEnd::Failed);
            Err(RunError::EnergyPlusFailed { code, errors: severe_and_fatal(&dir) })
        }
    }
}

fn path_arg(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

/// The sensors' and actuators' handles, known once EnergyPlus has read its input.
struct Handles {
    outputs: Vec<c_int>,
    inputs: Vec<c_int>,
}

/// One run's side of the callbacks.
struct Exchange<'a> {
    functions: &'a Functions,
    plan: &'a ApiPlan,
    controller: &'a mut (dyn Controller + 'a),
    log: std::fs::File,
    handles: Option<Handles>,
    /// System-step variables summed over the zone step under way.
    accumulated: Vec<f64>,
    /// What ExternalInterface would send: each output as kept over the
    /// last zone step.
    kept: Vec<f64>,
    outputs: Vec<f64>,
    inputs: Vec<f64>,
    warned: Vec<bool>,
    exchanges: u64,
    steps: u64,
    clamped: u64,
    last_time: f64,
    step_s: f64,
    first_exchange: Option<Instant>,
    last_exchange: Option<Instant>,
    failure: Option<SessionError>,
}

/// Where a callback comes from.
#[derive(Debug, Clone, Copy)]
enum Event {
    BeginZoneStep,
    EndSystemStep,
    EndZoneStep,
}

thread_local! {
    /// The run on this thread, while `energyplus()` runs.
    static ACTIVE: Cell<Option<NonNull<Exchange<'static>>>> = const { Cell::new(None) };
}

/// Clears [`ACTIVE`] however `energyplus()` returns.
struct Active;

impl Drop for Active {
    fn drop(&mut self) {
        ACTIVE.with(|active| active.set(None));
    }
}

extern "C" fn on_begin_zone_step(state: State) {
    dispatch(state, Event::BeginZoneStep);
}

extern "C" fn on_end_system_step(state: State) {
    dispatch(state, Event::EndSystemStep);
}

extern "C" fn on_end_zone_step(state: State) {
    dispatch(state, Event::EndZoneStep);
}

extern "C" fn on_stdout(message: *const c_char) {
    if message.is_null() {
        return;
    }
    // SAFETY: EnergyPlus passes a NUL-terminated string that lives for the call.
    let message = unsafe { CStr::from_ptr(message) }.to_bytes();
    with_active(|exchange| {
        let _ = exchange.log.write_all(message);
        let _ = exchange.log.write_all(b"\n");
    });
}

fn with_active(f: impl FnOnce(&mut Exchange<'static>)) {
    if let Some(mut exchange) = ACTIVE.with(Cell::get) {
        // SAFETY: set by `Exchange::run` on this thread for the duration of
        // `energyplus()`, which makes these calls; nothing else holds it then.
        f(unsafe { exchange.as_mut() });
    }
}

/// A panic must not unwind into EnergyPlus's C++ frames: it is caught, and
/// it, or an error, stops the simulation.
fn dispatch(state: State, event: Event) {
    with_active(|exchange| {
        if exchange.failure.is_some() {
            return;
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| exchange.on(state, event)));
        let kind = match outcome {
            Ok(Ok(())) => return,
            Ok(Err(kind)) => kind,
            Err(panic) => SessionErrorKind::Panicked(panic_message(&*panic)),
        };
        let time = (exchange.exchanges > 0).then_some(exchange.last_time);
        exchange.failure = Some(SessionError { exchange: exchange.exchanges, time, kind });
        // SAFETY: a live state, in its own callback.
        unsafe { (exchange.functions.stop)(state) };
    });
}

pub(crate) fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

impl<'a> Exchange<'a> {
    fn new(
        library: &'a Library,
        plan: &'a ApiPlan,
        controller: &'a mut (dyn Controller + 'a),
        log: std::fs::File,
    ) -> Exchange<'a> {
        let (outputs, inputs) = (plan.spec.outputs.len(), plan.spec.inputs.len());
        Exchange {
            functions: &library.functions,
            plan,
            controller,
            log,
            handles: None,
            accumulated: vec![0.0; outputs],
            kept: vec![0.0; outputs],
            outputs: vec![0.0; outputs],
            inputs: vec![0.0; inputs],
            warned: vec![false; inputs],
            exchanges: 0,
            steps: 0,
            clamped: 0,
            last_time: 0.0,
            step_s: 0.0,
            first_exchange: None,
            last_exchange: None,
            failure: None,
        }
    }

    /// Runs `energyplus()` on a fresh state with this run's callbacks,
    /// then the exchange after the last step; returns EnergyPlus's code.
    fn run(&mut self, args: &[CString]) -> c_int {
        let f = self.functions;
        let argv: Vec<*const c_char> = args.iter().map(|a| a.as_ptr()).collect();
        // SAFETY: the API's functions on a state of its own making, deleted
        // only after `energyplus()` has returned. ACTIVE points at `self`
        // while EnergyPlus may call back, and is cleared by `Active`.
        unsafe {
            let state = (f.state_new)();
            (f.set_console_output)(state, 0);
            (f.on_stdout)(state, on_stdout);
            (f.on_begin_zone_step)(state, on_begin_zone_step);
            (f.on_end_system_step)(state, on_end_system_step);
            (f.on_end_zone_step)(state, on_end_zone_step);
            let code = {
                let _active = Active;
                let this: NonNull<Exchange<'static>> = NonNull::from(&mut *self).cast();
                ACTIVE.with(|active| active.set(Some(this)));
                let code = (f.energyplus)(state, argv.len() as c_int, argv.as_ptr());
                // ExternalInterface's "one last call", after the run period's last step.
                if code == 0 && self.failure.is_none() && self.exchanges > 0 {
                    let outputs = self.kept.clone();
                    dispatch_final(self, &outputs);
                }
                code
            };
            (f.state_delete)(state);
            code
        }
    }

    fn on(&mut self, state: State, event: Event) -> Result<(), SessionErrorKind> {
        let f = self.functions;
        if self.handles.is_none() {
            // SAFETY: a live state, in its own callback.
            if unsafe { (f.data_ready)(state) } == 0 {
                return Ok(());
            }
            self.handles = Some(self.resolve(state)?);
        }
        let handles = self.handles.as_ref().expect("resolved above");
        let value = |handle: c_int| {
            // SAFETY: a handle EnergyPlus gave for this state.
            unsafe { (f.variable_value)(state, handle) }
        };
        match event {
            Event::EndSystemStep => {
                // SAFETY: a live state, in its own callback.
                let share = unsafe { (f.system_step_h)(state) / (f.zone_step_h)(state) };
                for ((sum, reporting), &handle) in self.accumulated.iter_mut().zip(&self.plan.reporting).zip(&handles.outputs) {
                    if reporting.system_step {
                        *sum += if reporting.summed { value(handle) } else { value(handle) * share };
                    }
                }
            }
            Event::EndZoneStep => {
                for (index, &handle) in handles.outputs.iter().enumerate() {
                    self.kept[index] = if self.plan.reporting[index].system_step {
                        std::mem::take(&mut self.accumulated[index])
                    } else {
                        value(handle)
                    };
                }
            }
            Event::BeginZoneStep => {
                // SAFETY: a live state, in its own callback.
                let exchanging = unsafe { (f.warmup)(state) == 0 && (f.kind_of_sim)(state) == RUN_PERIOD_WEATHER };
                if !exchanging {
                    return Ok(());
                }
                if self.exchanges == 0 {
                    // SAFETY: as above.
                    self.step_s = unsafe { (f.zone_step_h)(state) } * 3600.0;
                    self.first_exchange = Some(Instant::now());
                    for (output, &handle) in self.outputs.iter_mut().zip(&handles.outputs) {
                        *output = value(handle);
                    }
                } else {
                    self.outputs.copy_from_slice(&self.kept);
                }
                if let Some(Fault::Abort { at_exchange }) = self.plan.fault {
                    if at_exchange == self.exchanges {
                        tracing::error!(at_exchange, "injected fault: aborting inside EnergyPlus");
                        std::process::abort();
                    }
                }
                let outputs = std::mem::take(&mut self.outputs);
                let decided = self.decide(&outputs);
                self.outputs = outputs;
                decided?;
                let handles = self.handles.as_ref().expect("resolved above");
                for (&handle, &value) in handles.inputs.iter().zip(&self.inputs) {
                    // SAFETY: an actuator handle EnergyPlus gave for this state.
                    unsafe { (f.set_actuator)(state, handle, value) };
                }
            }
        }
        Ok(())
    }

    /// One exchange: the controller's decision, checked and clamped as the
    /// BCVTB session does.
    fn decide(&mut self, outputs: &[f64]) -> Result<(), SessionErrorKind> {
        let time = self.exchanges as f64 * self.step_s;
        let step = Step { time, index: self.exchanges, outputs };
        self.last_time = time;
        self.controller.decide(&step, &mut self.inputs).map_err(SessionErrorKind::Controller)?;
        for ((value, input), warned) in self.inputs.iter_mut().zip(&self.plan.spec.inputs).zip(&mut self.warned) {
            if !value.is_finite() {
                return Err(SessionErrorKind::NonFiniteInput { input: input.input.name().to_owned(), value: *value });
            }
            if *value < input.min || *value > input.max {
                if !*warned {
                    tracing::warn!(
                        input = %input.input.name(), value = *value, min = input.min, max = input.max,
                        "controller value out of range; clamping (warned once per input and run)"
                    );
                    *warned = true;
                }
                *value = value.clamp(input.min, input.max);
                self.clamped += 1;
            }
        }
        self.exchanges += 1;
        if time > 0.0 {
            self.steps += 1;
        }
        self.last_exchange = Some(Instant::now());
        Ok(())
    }

    fn resolve(&self, state: State) -> Result<Handles, SessionErrorKind> {
        let f = self.functions;
        let text = |s: &str| CString::new(s).map_err(|_| SessionErrorKind::Unresolved(format!("{s:?} holds a NUL")));
        let mut outputs = Vec::with_capacity(self.plan.spec.outputs.len());
        for output in &self.plan.spec.outputs {
            let (name, key) = (text(&output.name)?, text(&output.key)?);
            // SAFETY: a live state and NUL-terminated strings.
            let handle = unsafe { (f.variable_handle)(state, name.as_ptr(), key.as_ptr()) };
            if handle < 0 {
                return Err(SessionErrorKind::Unresolved(format!(
                    "EnergyPlus reports no {:?} for {:?}",
                    output.name, output.key
                )));
            }
            outputs.push(handle);
        }
        let mut inputs = Vec::with_capacity(self.plan.spec.inputs.len());
        for input in &self.plan.spec.inputs {
            let Input::Schedule(schedule) = &input.input else {
                return Err(SessionErrorKind::Unresolved(format!(
                    "{} is an ExternalInterface:Variable, which only BCVTB sets",
                    input.input.name()
                )));
            };
            let (component, control, key) = (text("Schedule:Constant")?, text("Schedule Value")?, text(schedule)?);
            // SAFETY: a live state and NUL-terminated strings.
            let handle = unsafe { (f.actuator_handle)(state, component.as_ptr(), control.as_ptr(), key.as_ptr()) };
            if handle < 0 {
                return Err(SessionErrorKind::Unresolved(format!(
                    "EnergyPlus has no Schedule:Constant {schedule:?} to actuate"
                )));
            }
            inputs.push(handle);
        }
        Ok(Handles { outputs, inputs })
    }

    fn summary(&self, started: Instant) -> SessionSummary {
        SessionSummary {
            exchanges: self.exchanges,
            steps: self.steps,
            last_time: self.last_time,
            clamped: self.clamped,
            wall: self.last_exchange.map(|at| at.duration_since(self.first_exchange.unwrap_or(started))).unwrap_or(Duration::ZERO),
        }
    }
}

/// The exchange after the last step: its values are decided (a learner
/// sees the last step's outcome) and go nowhere, as over BCVTB.
fn dispatch_final(exchange: &mut Exchange<'_>, outputs: &[f64]) {
    let outcome = catch_unwind(AssertUnwindSafe(|| exchange.decide(outputs)));
    let kind = match outcome {
        Ok(Ok(())) => return,
        Ok(Err(kind)) => kind,
        Err(panic) => SessionErrorKind::Panicked(panic_message(&*panic)),
    };
    exchange.failure =
        Some(SessionError { exchange: exchange.exchanges, time: Some(exchange.last_time), kind });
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
