//! `libenergyplusapi`, opened at run time (libloading): the functions of
//! its C API that the worker calls.

use std::ffi::{c_char, c_int, c_void};
use std::path::{Path, PathBuf};

pub(crate) type State = *mut c_void;
pub(crate) type Callback = extern "C" fn(State);

/// The functions of the API this transport calls (`api/runtime.h`,
/// `api/datatransfer.h`, `api/state.h`).
pub(crate) struct Functions {
    pub(crate) state_new: unsafe extern "C" fn() -> State,
    pub(crate) energyplus: unsafe extern "C" fn(State, c_int, *const *const c_char) -> c_int,
    pub(crate) set_console_output: unsafe extern "C" fn(State, c_int),
    pub(crate) on_stdout: unsafe extern "C" fn(State, extern "C" fn(*const c_char)),
    pub(crate) on_begin_zone_step: unsafe extern "C" fn(State, Callback),
    pub(crate) on_end_system_step: unsafe extern "C" fn(State, Callback),
    pub(crate) on_end_zone_step: unsafe extern "C" fn(State, Callback),
    pub(crate) stop: unsafe extern "C" fn(State),
    pub(crate) data_ready: unsafe extern "C" fn(State) -> c_int,
    pub(crate) variable_handle: unsafe extern "C" fn(State, *const c_char, *const c_char) -> c_int,
    pub(crate) variable_value: unsafe extern "C" fn(State, c_int) -> f64,
    pub(crate) actuator_handle: unsafe extern "C" fn(State, *const c_char, *const c_char, *const c_char) -> c_int,
    pub(crate) set_actuator: unsafe extern "C" fn(State, c_int, f64),
    pub(crate) warmup: unsafe extern "C" fn(State) -> c_int,
    pub(crate) kind_of_sim: unsafe extern "C" fn(State) -> c_int,
    pub(crate) system_step_h: unsafe extern "C" fn(State) -> f64,
    pub(crate) zone_step_h: unsafe extern "C" fn(State) -> f64,
}

/// A loaded `libenergyplusapi`.
pub struct Library {
    pub(crate) functions: Functions,
    pub path: PathBuf,
    // Kept last: the functions point into it.
    _library: libloading::Library,
}

/// Why EnergyPlus cannot run through its API.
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

impl Library {
    /// Loads the library at `path` and finds the functions it must have
    /// (a worker loads it once, for its one run).
    pub fn load(path: &Path) -> Result<Library, ApiError> {
        let library = open_library(path).map_err(|source| ApiError::Load { path: path.to_owned(), source })?;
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

fn open_library(path: &Path) -> Result<libloading::Library, libloading::Error> {
    // SAFETY: loading runs the library's static initialisers; EnergyPlus's
    // touch nothing of ours (the worker process holds nothing else).
    unsafe { libloading::Library::new(path) }
}
