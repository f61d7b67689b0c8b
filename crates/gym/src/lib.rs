//! `octopus_gym._core`: the binding of `octopus_env::env` for Python. It turns
//! arguments into the core's types and results into Python's, and nothing
//! else: the spaces, the episode, the reward and the metrics are the Rust
//! core's, and `octopus_gym.OctopusEnv` (Python) declares the Gymnasium
//! API over this.
//!
//! Every wait on EnergyPlus releases the GIL, so environments in threads
//! overlap, and checks Python's signals every 50 ms, so that Ctrl-C ends the
//! episode and its EnergyPlus instead of waiting for them.

use std::sync::Mutex;

use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use octopus_env::env::{Env, EnvConfig, EnvError, ResetOptions, StepView};

pyo3::create_exception!(
    _core,
    OctopusError,
    PyRuntimeError,
    "Octopus or EnergyPlus failed: the text is the one the octopus command line gives."
);

/// One environment: the core behind a lock, so that the GIL can be let go
/// while it waits.
#[pyclass(module = "octopus_gym._core")]
struct Core {
    env: Mutex<Env>,
}

fn env_error(error: EnvError, interrupt: &mut Option<PyErr>) -> PyErr {
    match error {
        EnvError::Action(text) => PyValueError::new_err(text),
        EnvError::Interrupted => interrupt.take().unwrap_or_else(|| OctopusError::new_err("interrupted")),
        EnvError::Other(error) => OctopusError::new_err(format!("{error:#}")),
    }
}

/// Python's signals, asked from a thread that let the GIL go: a pending
/// KeyboardInterrupt is kept to be raised once the episode has ended.
fn signals(interrupt: &mut Option<PyErr>) -> impl FnMut() -> bool + '_ {
    move || match Python::attach(|py| py.check_signals()) {
        Ok(()) => false,
        Err(error) => {
            *interrupt = Some(error);
            true
        }
    }
}

fn lock(env: &Mutex<Env>) -> std::sync::MutexGuard<'_, Env> {
    env.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// `f` on the environment, waiting for it without the GIL: another thread
/// may hold it in a step, and that step needs the GIL to check signals.
fn with_env<R: Send>(py: Python<'_>, env: &Mutex<Env>, f: impl FnOnce(&mut Env) -> R + Send) -> R {
    py.detach(|| f(&mut lock(env)))
}

fn info<'py>(py: Python<'py>, view: &StepView) -> PyResult<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    info.set_item("time", view.time)?;
    info.set_item("date", view.clock.format("%Y-%m-%dT%H:%M:%S").to_string())?;
    if let (Some(terms), Some(measures)) = (view.reward, view.measures) {
        let parts = PyDict::new(py);
        parts.set_item("energy_kwh", terms.energy_kwh)?;
        parts.set_item("thermal", terms.thermal)?;
        parts.set_item("visual", terms.visual)?;
        parts.set_item("air", terms.air)?;
        info.set_item("reward_terms", parts)?;
        info.set_item("energy_kwh", measures.energy_kwh())?;
        info.set_item("hvac_kwh", measures.hvac_kwh)?;
        info.set_item("lights_kwh", measures.lights_kwh)?;
        info.set_item("heating_kwh", measures.heating_kwh)?;
        info.set_item("cooling_kwh", measures.cooling_kwh)?;
        info.set_item("fans_kwh", measures.fans_kwh)?;
        info.set_item("pmv", measures.pmv)?;
        info.set_item("illuminance", measures.illuminance)?;
        info.set_item("co2", measures.co2)?;
        info.set_item("occupied", measures.occupied)?;
    }
    Ok(info)
}

fn observation<'py>(py: Python<'py>, view: &StepView) -> Bound<'py, PyArray1<f32>> {
    PyArray1::from_iter(py, view.observation.iter().map(|&value| value as f32))
}

/// A step's `(observation, reward, truncated, info)`.
type Stepped<'py> = (Bound<'py, PyArray1<f32>>, f64, bool, Bound<'py, PyDict>);

#[pymethods]
impl Core {
    /// `config`: `octopus_env::env::EnvConfig` as JSON.
    #[new]
    fn new(py: Python<'_>, config: &str) -> PyResult<Core> {
        let config: EnvConfig = serde_json::from_str(config)
            .map_err(|error| PyValueError::new_err(format!("invalid environment settings: {error}")))?;
        let env = py.detach(|| Env::new(config)).map_err(|error| OctopusError::new_err(format!("{error:#}")))?;
        Ok(Core { env: Mutex::new(env) })
    }

    /// The spaces, as plain values for the Python front to declare.
    fn spaces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let spaces = with_env(py, &self.env, |env| env.spaces());
        let out = PyDict::new(py);
        out.set_item("state_names", spaces.state_names)?;
        out.set_item("observation_low", spaces.observation_low)?;
        out.set_item("observation_high", spaces.observation_high)?;
        out.set_item("action_kind", spaces.action_kind.name())?;
        out.set_item("action_names", spaces.action_names)?;
        out.set_item("branch_names", spaces.branch_names)?;
        out.set_item("branch_sizes", spaces.branch_sizes)?;
        out.set_item("action_low", spaces.action_low)?;
        out.set_item("action_high", spaces.action_high)?;
        Ok(out)
    }

    /// A fresh episode up to its first exchange; `options`:
    /// `octopus_env::env::ResetOptions` as JSON.
    fn reset<'py>(&self, py: Python<'py>, options: &str) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let options: ResetOptions = serde_json::from_str(options)
            .map_err(|error| PyValueError::new_err(format!("invalid reset options: {error}")))?;
        let mut interrupt = None;
        let view = py
            .detach(|| lock(&self.env).reset(&options, &mut signals(&mut interrupt)))
            .map_err(|error| env_error(error, &mut interrupt))?;
        Ok((observation(py, &view), info(py, &view)?))
    }

    /// Applies `action` (float64: level indices or physical values) and
    /// returns `(observation, reward, truncated, info)`.
    fn step<'py>(&self, py: Python<'py>, action: Vec<f64>) -> PyResult<Stepped<'py>> {
        let mut interrupt = None;
        let outcome = py
            .detach(|| lock(&self.env).step(&action, &mut signals(&mut interrupt)))
            .map_err(|error| env_error(error, &mut interrupt))?;
        let reward = outcome.view.reward.map_or(0.0, |terms| terms.reward);
        let info = info(py, &outcome.view)?;
        if let Some(summary) = &outcome.episode {
            let json = py.import("json")?;
            info.set_item("episode", json.call_method1("loads", (summary.to_string(),))?)?;
        }
        Ok((observation(py, &outcome.view), reward, outcome.truncated, info))
    }

    /// Ends any episode and its EnergyPlus; harmless twice.
    fn close(&self, py: Python<'_>) {
        with_env(py, &self.env, |env| env.close());
    }

    #[getter]
    fn workdir(&self, py: Python<'_>) -> String {
        with_env(py, &self.env, |env| env.workdir().display().to_string())
    }

    #[getter]
    fn episode_dir(&self, py: Python<'_>) -> Option<String> {
        with_env(py, &self.env, |env| env.episode_dir().map(|dir| dir.display().to_string()))
    }
}

/// The rules' names (`OctopusEnv(rules=…)`, `[training.rules]`; the
/// window's parts as `window.NAME`), from the core's one definition of them.
#[pyfunction]
fn rule_names() -> Vec<&'static str> {
    octopus_env::env::Rules::names()
}

/// The rules a checkpoint's state (`state.json`'s text) records, as JSON
/// in the form `OctopusEnv(rules=…)` takes; read as greedy runs read them,
/// states written before the rules were one value included.
#[pyfunction]
fn checkpoint_rules(state: &str) -> PyResult<String> {
    let invalid = |error: serde_json::Error| PyValueError::new_err(format!("invalid checkpoint state: {error}"));
    let state: serde_json::Value = serde_json::from_str(state).map_err(invalid)?;
    let rules = octopus_env::env::rules_of_state(&state).map_err(invalid)?;
    Ok(serde_json::to_string(&rules).expect("the rules serialise"))
}

/// The bundled models as `octopus models --json` lists them (name,
/// zones, actuated roles, default weather, Gymnasium id), as JSON.
#[pyfunction]
fn bundled_models() -> PyResult<String> {
    let listed = octopus_env::models::listings().map_err(|error| OctopusError::new_err(format!("{error:#}")))?;
    Ok(serde_json::to_string(&listed).expect("the listing serialises"))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Core>()?;
    m.add_function(wrap_pyfunction!(rule_names, m)?)?;
    m.add_function(wrap_pyfunction!(checkpoint_rules, m)?)?;
    m.add_function(wrap_pyfunction!(bundled_models, m)?)?;
    m.add("OctopusError", m.py().get_type::<OctopusError>())?;
    Ok(())
}
