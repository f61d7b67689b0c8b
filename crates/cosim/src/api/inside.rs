//! The worker's side: one `energyplus()` run on a fresh state, its
//! callbacks, and each exchange handed to a [`Peer`] (the parent, through
//! the shared page of `waiting`).
//!
//! What the peer sees is what an ExternalInterface exchange sends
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
//!
//! The callbacks carry no user pointer: they find the run through a
//! thread-local, set while `energyplus()` runs.

use std::cell::Cell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::io::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::NonNull;

use super::library::{Functions, Library, State};
use super::wire::WorkerConfig;

/// `Constant::KindOfSim::RunPeriodWeather`: the weather-file run period,
/// the only kind of environment ExternalInterface exchanges in.
const RUN_PERIOD_WEATHER: c_int = 3;

/// Who answers each exchange.
pub trait Peer {
    /// Fills `inputs` for the step that starts at `time`; an error stops
    /// the simulation.
    fn exchange(&mut self, time: f64, outputs: &[f64], inputs: &mut [f64]) -> Result<(), String>;
}

/// How a run ended.
#[derive(Debug, PartialEq)]
pub struct Ended {
    /// `energyplus()`'s code.
    pub code: c_int,
    pub exchanges: u64,
    /// Why the run was stopped, if it was.
    pub stopped: Option<String>,
}

/// Runs EnergyPlus as `config` says, on this thread, with `peer` answering.
pub fn run(library: &Library, config: &WorkerConfig, peer: &mut dyn Peer, log: std::fs::File) -> Ended {
    let mut run = Run::new(&library.functions, config, peer, log);
    let mut args = vec![CString::new("energyplus").expect("no NUL")];
    args.extend(config.energyplus_args.iter().map(|a| CString::new(a.as_str()).expect("arguments hold no NUL")));
    let code = run.run(&args);
    Ended { code, exchanges: run.exchanges, stopped: run.stopped }
}

/// The sensors' and actuators' handles, known once EnergyPlus has read its input.
struct Handles {
    outputs: Vec<c_int>,
    inputs: Vec<c_int>,
}

struct Run<'a> {
    functions: &'a Functions,
    config: &'a WorkerConfig,
    peer: &'a mut dyn Peer,
    log: std::fs::File,
    handles: Option<Handles>,
    /// System-step variables summed over the zone step under way.
    accumulated: Vec<f64>,
    /// What ExternalInterface would send: each output as kept over the
    /// last zone step.
    kept: Vec<f64>,
    outputs: Vec<f64>,
    inputs: Vec<f64>,
    exchanges: u64,
    step_s: f64,
    stopped: Option<String>,
}

/// Where a callback comes from.
#[derive(Debug, Clone, Copy)]
enum Event {
    ZoneBegins,
    SystemStepEnds,
    ZoneEnds,
}

thread_local! {
    /// The run on this thread, while `energyplus()` runs.
    static ACTIVE: Cell<Option<NonNull<Run<'static>>>> = const { Cell::new(None) };
}

/// Clears [`ACTIVE`] however `energyplus()` returns.
struct Active;

impl Drop for Active {
    fn drop(&mut self) {
        ACTIVE.with(|active| active.set(None));
    }
}

extern "C" fn on_begin_zone_step(state: State) {
    dispatch(state, Event::ZoneBegins);
}

extern "C" fn on_end_system_step(state: State) {
    dispatch(state, Event::SystemStepEnds);
}

extern "C" fn on_end_zone_step(state: State) {
    dispatch(state, Event::ZoneEnds);
}

extern "C" fn on_stdout(message: *const c_char) {
    if message.is_null() {
        return;
    }
    // SAFETY: EnergyPlus passes a NUL-terminated string that lives for the call.
    let message = unsafe { CStr::from_ptr(message) }.to_bytes();
    with_active(|run| {
        let _ = run.log.write_all(message);
        let _ = run.log.write_all(b"\n");
    });
}

fn with_active(f: impl FnOnce(&mut Run<'static>)) {
    if let Some(mut run) = ACTIVE.with(Cell::get) {
        // SAFETY: set by `Run::run` on this thread for the duration of
        // `energyplus()`, which makes these calls; nothing else holds it then.
        f(unsafe { run.as_mut() });
    }
}

/// A panic must not unwind into EnergyPlus's C++ frames: it is caught, and
/// it, or an error, stops the simulation.
fn dispatch(state: State, event: Event) {
    with_active(|run| {
        if run.stopped.is_some() {
            return;
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| run.on(state, event)));
        let why = match outcome {
            Ok(Ok(())) => return,
            Ok(Err(why)) => why,
            Err(panic) => format!("the worker panicked: {}", panic_message(&*panic)),
        };
        run.stopped = Some(why);
        // SAFETY: a live state, in its own callback.
        unsafe { (run.functions.stop)(state) };
    });
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

impl<'a> Run<'a> {
    fn new(functions: &'a Functions, config: &'a WorkerConfig, peer: &'a mut dyn Peer, log: std::fs::File) -> Run<'a> {
        let (outputs, inputs) = (config.outputs.len(), config.inputs.len());
        Run {
            functions,
            config,
            peer,
            log,
            handles: None,
            accumulated: vec![0.0; outputs],
            kept: vec![0.0; outputs],
            outputs: vec![0.0; outputs],
            inputs: vec![0.0; inputs],
            exchanges: 0,
            step_s: 0.0,
            stopped: None,
        }
    }

    /// `energyplus()` on a fresh state with this run's callbacks, then the
    /// exchange after the last step.
    fn run(&mut self, args: &[CString]) -> c_int {
        let f = self.functions;
        let argv: Vec<*const c_char> = args.iter().map(|a| a.as_ptr()).collect();
        // SAFETY: the API's functions on a state of its own making; the
        // process ends after this one run, so the state is never deleted
        // (EnergyPlus 25.2 keeps references into a deleted state: see the
        // module's parent). ACTIVE points at `self` while EnergyPlus may
        // call back, and is cleared by `Active`.
        unsafe {
            let state = (f.state_new)();
            (f.set_console_output)(state, 0);
            (f.on_stdout)(state, on_stdout);
            (f.on_begin_zone_step)(state, on_begin_zone_step);
            (f.on_end_system_step)(state, on_end_system_step);
            (f.on_end_zone_step)(state, on_end_zone_step);
            let _active = Active;
            let this: NonNull<Run<'static>> = NonNull::from(&mut *self).cast();
            ACTIVE.with(|active| active.set(Some(this)));
            let code = (f.energyplus)(state, argv.len() as c_int, argv.as_ptr());
            // ExternalInterface's "one last call", after the run period's last step.
            if code == 0 && self.stopped.is_none() && self.exchanges > 0 {
                let outputs = self.kept.clone();
                if let Err(why) = self.exchange(&outputs) {
                    self.stopped = Some(why);
                }
            }
            code
        }
    }

    fn on(&mut self, state: State, event: Event) -> Result<(), String> {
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
            Event::SystemStepEnds => {
                // SAFETY: a live state, in its own callback.
                let share = unsafe { (f.system_step_h)(state) / (f.zone_step_h)(state) };
                for ((sum, (_, _, reporting)), &handle) in
                    self.accumulated.iter_mut().zip(&self.config.outputs).zip(&handles.outputs)
                {
                    if reporting.system_step {
                        *sum += if reporting.summed { value(handle) } else { value(handle) * share };
                    }
                }
            }
            Event::ZoneEnds => {
                for (index, &handle) in handles.outputs.iter().enumerate() {
                    self.kept[index] = if self.config.outputs[index].2.system_step {
                        std::mem::take(&mut self.accumulated[index])
                    } else {
                        value(handle)
                    };
                }
            }
            Event::ZoneBegins => {
                // SAFETY: a live state, in its own callback.
                let exchanging = unsafe { (f.warmup)(state) == 0 && (f.kind_of_sim)(state) == RUN_PERIOD_WEATHER };
                if !exchanging {
                    return Ok(());
                }
                let mut outputs = std::mem::take(&mut self.outputs);
                if self.exchanges == 0 {
                    // SAFETY: as above.
                    self.step_s = unsafe { (f.zone_step_h)(state) } * 3600.0;
                    for (output, &handle) in outputs.iter_mut().zip(&handles.outputs) {
                        *output = value(handle);
                    }
                } else {
                    outputs.copy_from_slice(&self.kept);
                }
                if self.config.abort_at == Some(self.exchanges) {
                    // The tests' crash of EnergyPlus: this process ends here.
                    std::process::abort();
                }
                if self.config.nan_at == Some(self.exchanges) {
                    // The tests' EnergyPlus that reports a value it cannot have.
                    if let Some(first) = outputs.first_mut() {
                        *first = f64::NAN;
                    }
                }
                let exchanged = self.exchange(&outputs);
                self.outputs = outputs;
                exchanged?;
                let handles = self.handles.as_ref().expect("resolved above");
                for (&handle, &value) in handles.inputs.iter().zip(&self.inputs) {
                    // SAFETY: an actuator handle EnergyPlus gave for this state.
                    unsafe { (f.set_actuator)(state, handle, value) };
                }
            }
        }
        Ok(())
    }

    fn exchange(&mut self, outputs: &[f64]) -> Result<(), String> {
        let time = self.exchanges as f64 * self.step_s;
        self.peer.exchange(time, outputs, &mut self.inputs)?;
        self.exchanges += 1;
        Ok(())
    }

    fn resolve(&self, state: State) -> Result<Handles, String> {
        let f = self.functions;
        let text = |s: &str| CString::new(s).map_err(|_| format!("{s:?} holds a NUL"));
        let mut outputs = Vec::with_capacity(self.config.outputs.len());
        for (key, name, _) in &self.config.outputs {
            let (name_c, key_c) = (text(name)?, text(key)?);
            // SAFETY: a live state and NUL-terminated strings.
            let handle = unsafe { (f.variable_handle)(state, name_c.as_ptr(), key_c.as_ptr()) };
            if handle < 0 {
                return Err(format!("EnergyPlus reports no {name:?} for {key:?}"));
            }
            outputs.push(handle);
        }
        let mut inputs = Vec::with_capacity(self.config.inputs.len());
        for schedule in &self.config.inputs {
            let (component, control, key) = (text("Schedule:Constant")?, text("Schedule Value")?, text(schedule)?);
            // SAFETY: a live state and NUL-terminated strings.
            let handle = unsafe { (f.actuator_handle)(state, component.as_ptr(), control.as_ptr(), key.as_ptr()) };
            if handle < 0 {
                return Err(format!("EnergyPlus has no Schedule:Constant {schedule:?} to actuate"));
            }
            inputs.push(handle);
        }
        Ok(Handles { outputs, inputs })
    }
}
