//! One co-simulation of a building, as every command runs it: the model's
//! controllable copy, the weather (varied or not), the run period, the
//! controller, and EnergyPlus spawned on them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use anyhow::{bail, ensure, Context, Result};
use octopus_building::{
    BuildingController, BuildingSetup, CappedHeating, DaylightDimmed, DaylightDimming, DaylightReading, FixedPolicy,
    HeatingSetback, Holding, HourlyTemperature, InWireOrder, LockedWindow, OfficeHours, Policy, RuleBased,
    RuleBasedSetback, WindowGuard, WindowLockout,
};
use octopus_control::Setback;
use octopus_cosim::energyplus::locate_validator_python;
use octopus_cosim::{EnergyPlus, ModelInput, RunPlan, Wiring};

use crate::config::{
    self, fixed_actuation, parse_period, seconds, session_options, ConfigFile, ControllerEntry, Model, Period,
    PinChoice, TransportChoice, CALENDAR_YEAR,
};

/// Default patience for EnergyPlus to connect: sizing and the first warm-up
/// day run before it does.
const DEFAULT_CONNECT_TIMEOUT_S: f64 = 300.0;

pub fn wiring(model: &Model, config: &ConfigFile, version: Option<octopus_cosim::Version>) -> Wiring {
    let schedule_suffix = config
        .energyplus
        .schedule_suffix
        .clone()
        .unwrap_or_else(|| version.map(|v| v.schedule_suffix()).unwrap_or("_xi_dy_").to_owned());
    Wiring { spec: model.session_spec(), schedule_suffix }
}

/// The run period: the one asked for, else the IDF's first `RunPeriod`,
/// placed in [`CALENDAR_YEAR`].
pub fn run_period(model: &Model, idf: &str, asked: Option<&str>) -> Result<Period> {
    if let Some(asked) = asked {
        return parse_period(asked);
    }
    let objects = octopus_idf::objects(idf).with_context(|| format!("cannot read {}", model.idf.display()))?;
    let period = objects
        .iter()
        .find(|o| o.is("RunPeriod"))
        .with_context(|| format!("{} has no RunPeriod; choose one with --period", model.idf.display()))?;
    let number = |index: usize| -> Result<u32> {
        let field = period
            .field(index)
            .with_context(|| format!("RunPeriod {} lacks field {}", period.name().unwrap_or(""), index + 1))?;
        field.parse().with_context(|| format!("RunPeriod field {field:?} is not a number"))
    };
    parse_period(&format!("{}/{}-{}/{}", number(1)?, number(2)?, number(4)?, number(5)?))
}

/// The model's controllable copy (see `octopus_idf::controllable_copy`).
pub fn controllable_model(
    model: &Model,
    period: Option<&str>,
    energyplus: Option<&EnergyPlus>,
    keep_output: bool,
    interface: octopus_idf::Interface,
) -> Result<(String, Period)> {
    let text =
        std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read the IDF {}", model.idf.display()))?;
    // Templates are expanded first, so that the mapping is checked against,
    // and edits, the objects they stand for, and the copy kept in the run
    // folder is what ran, over either transport.
    let templates = octopus_idf::has_hvac_templates(&text)
        .with_context(|| format!("cannot read the objects of {}", model.idf.display()))?;
    let text = match (templates, energyplus) {
        (false, _) => text,
        (true, Some(energyplus)) => octopus_cosim::preprocess::expand_objects(energyplus, &text)
            .with_context(|| format!("cannot expand {}", model.idf.display()))?,
        (true, None) => bail!(
            "{} has HVACTemplate objects, which ExpandObjects expands, and no EnergyPlus was found to run it",
            model.idf.display()
        ),
    };
    let period = run_period(model, &text, period)?;
    let dictionary = match energyplus {
        Some(energyplus) if model.check_variable_names => match setup_csv(energyplus) {
            Some(path) => Some(variable_dictionary(&path)?),
            None => {
                tracing::warn!("no SetupOutputVariables.csv beside EnergyPlus; sensor variable names are not checked");
                None
            }
        },
        _ => None,
    };
    let actuators: Vec<_> = model
        .roles
        .actuators
        .iter()
        .map(|a| octopus_idf::Actuator { role: a.role.name().into(), input: a.input.clone(), initial: a.initial })
        .collect();
    let observed: Vec<_> = model
        .roles
        .sensors
        .iter()
        .map(|s| octopus_idf::Observed { role: s.role.name().into(), key: s.key.clone(), variable: s.variable.clone() })
        .collect();
    let changes = octopus_idf::Changes {
        run_period: Some(octopus_idf::RunPeriod {
            name: period.name.clone(),
            begin: (chrono::Datelike::month(&period.begin), chrono::Datelike::day(&period.begin)),
            end: (chrono::Datelike::month(&period.end), chrono::Datelike::day(&period.end)),
            year: CALENDAR_YEAR,
        }),
        north_axis_deg: model.north_axis_deg,
        shading_every_timestep: slat_needs_timestep_shading(model, &text)?,
        quiet_output: !keep_output,
        interface,
    };
    let copy = octopus_idf::controllable_copy(&text, &actuators, &observed, &changes, dictionary.as_deref())
        .with_context(|| format!("cannot make {} controllable", model.idf.display()))?;
    Ok((copy, period))
}

/// The `SetupOutputVariables.csv` beside EnergyPlus: every output variable
/// it can report, and how it keeps each.
fn setup_csv(energyplus: &EnergyPlus) -> Option<PathBuf> {
    let csv = energyplus.binary.canonicalize().ok()?.parent()?.join("SetupOutputVariables.csv");
    csv.is_file().then_some(csv)
}

/// How a simulation's EnergyPlus runs.
#[derive(Clone)]
pub enum Transport {
    /// A spawned `energyplus`, over the BCVTB socket.
    Bcvtb,
    /// Through `libenergyplusapi`, in a worker process per run; with how
    /// EnergyPlus keeps each sensor's variable (see `octopus_cosim::api`).
    Api { worker: PathBuf, library: PathBuf, reporting: Vec<octopus_idf::Reporting> },
}

impl Transport {
    pub fn name(&self) -> &'static str {
        match self {
            Transport::Bcvtb => "bcvtb",
            Transport::Api { .. } => "api",
        }
    }

    fn interface(&self) -> octopus_idf::Interface {
        match self {
            Transport::Bcvtb => octopus_idf::Interface::Bcvtb,
            Transport::Api { .. } => octopus_idf::Interface::Api,
        }
    }
}

/// The transport `choice` makes of `energyplus` for `model`: `auto` takes
/// the API where it can be had, and says why not where it cannot.
pub fn transport(
    choice: TransportChoice,
    energyplus: &EnergyPlus,
    model: &Model,
    recording: bool,
) -> Result<Transport> {
    if choice == TransportChoice::Bcvtb {
        return Ok(Transport::Bcvtb);
    }
    let api = || -> Result<Transport> {
        ensure!(!recording, "a trace records BCVTB lines: recording needs --transport bcvtb");
        let path = octopus_cosim::api::library_beside(&energyplus.binary).with_context(|| {
            format!(
                "this EnergyPlus ({}) has no {} beside it",
                energyplus.binary.display(),
                octopus_cosim::api::LIBRARY_NAME
            )
        })?;
        let worker = api_worker().with_context(|| {
            format!(
                "no {} (built with the workspace: cargo build --release; or set $OCTOPUS_ENERGYPLUS_WORKER)",
                octopus_cosim::api::WORKER_NAME
            )
        })?;
        let csv = setup_csv(energyplus).context("no SetupOutputVariables.csv beside EnergyPlus")?;
        let dictionary = variable_dictionary(&csv)?;
        // A name the dictionary alone cannot decide is decided by its key's
        // class, for which the IDF is read, once, and only then.
        let mut objects = None;
        let mut reporting = Vec::with_capacity(model.roles.sensors.len());
        for sensor in &model.roles.sensors {
            let kind = match dictionary.reporting(&sensor.variable) {
                Err(octopus_idf::ReportingError::Ambiguous(_)) => {
                    if objects.is_none() {
                        let text = std::fs::read_to_string(&model.idf)
                            .with_context(|| format!("cannot read {}", model.idf.display()))?;
                        objects = Some(
                            octopus_idf::objects(&text)
                                .with_context(|| format!("cannot read {}", model.idf.display()))?,
                        );
                    }
                    dictionary.reporting_of(&sensor.variable, &sensor.key, objects.as_deref().unwrap_or_default())
                }
                decided => decided,
            };
            reporting.push(kind.with_context(|| sensor.role.name())?);
        }
        Ok(Transport::Api { worker, library: path, reporting })
    };
    match (choice, api()) {
        (_, Ok(api)) => Ok(api),
        (TransportChoice::Api, Err(error)) => Err(error.context("--transport api cannot run (try --transport bcvtb)")),
        (_, Err(error)) => {
            tracing::info!("EnergyPlus runs over BCVTB: {error:#}");
            Ok(Transport::Bcvtb)
        }
    }
}

/// The API's worker binary: `$OCTOPUS_ENERGYPLUS_WORKER`, else beside this
/// executable (a test's is one folder further down), else in the
/// checkout's `target/release` or `target/debug` (the Python environment's
/// executable is Python).
fn api_worker() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("OCTOPUS_ENERGYPLUS_WORKER") {
        return Some(PathBuf::from(path)).filter(|p| p.is_file());
    }
    let name = octopus_cosim::api::WORKER_NAME;
    let exe = std::env::current_exe().ok();
    let beside = exe.iter().flat_map(|exe| exe.ancestors().skip(1).take(2).map(|dir| dir.join(name)));
    let root = config::project_root();
    let built = ["release", "debug"].map(|profile| root.join("target").join(profile).join(name));
    beside.chain(built).find(|path| path.is_file())
}

/// Files read once a process, by path: a training run prepares a thousand
/// episodes from the same inputs.
type ReadOnce<T> = std::sync::OnceLock<std::sync::Mutex<std::collections::HashMap<PathBuf, Arc<T>>>>;

fn read_once<T>(cache: &'static ReadOnce<T>, path: &Path, read: impl FnOnce(&Path) -> Result<T>) -> Result<Arc<T>> {
    let mut cached = cache.get_or_init(Default::default).lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(value) = cached.get(path) {
        return Ok(value.clone());
    }
    let value = Arc::new(read(path)?);
    cached.insert(path.to_owned(), value.clone());
    Ok(value)
}

/// A weather file (1.6 MB of EPW).
pub fn weather_file(path: &Path) -> Result<Arc<octopus_weather::Epw>> {
    static READ: ReadOnce<octopus_weather::Epw> = std::sync::OnceLock::new();
    read_once(&READ, path, |path| {
        octopus_weather::Epw::read(path).context("cannot read the weather file (choose one with --weather)")
    })
}

/// EnergyPlus's output variable names (0.9 MB of CSV).
fn variable_dictionary(path: &Path) -> Result<Arc<octopus_idf::VariableDictionary>> {
    static READ: ReadOnce<octopus_idf::VariableDictionary> = std::sync::OnceLock::new();
    read_once(&READ, path, |path| {
        let csv = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        octopus_idf::VariableDictionary::from_setup_csv(&csv).context("cannot read SetupOutputVariables.csv")
    })
}

/// Whether the copy must update shading every time step: the controller
/// moves the slats, and with periodic updates EnergyPlus would recompute the
/// daylight through the blind only every few days, at the angle of the day.
fn slat_needs_timestep_shading(model: &Model, text: &str) -> Result<bool> {
    if !model.roles.has(octopus_building::Actuator::SlatAngle) {
        return Ok(false);
    }
    let update = octopus_idf::shading_update(text).with_context(|| format!("cannot read {}", model.idf.display()))?;
    match update {
        octopus_idf::ShadingUpdate::Timestep => Ok(false),
        octopus_idf::ShadingUpdate::Periodic { days, object } => {
            let which =
                if object { "its ShadowCalculation" } else { "EnergyPlus's default (no ShadowCalculation object)" };
            tracing::warn!(
                "{}: {which} updates shading every {days} days, so daylight through the blind would follow \
                 slat_angle only at those updates; the copy sets ShadowCalculation's update frequency method to \
                 Timestep (about 25 % slower)",
                model.idf.display()
            );
            Ok(true)
        }
    }
}

/// A fixed controller's values (and held ones) are also the warm-up values: EnergyPlus
/// settles the building before the first exchange, and a what-if run should
/// settle at the values it asks about.
pub fn warm_up_at_fixed_values(model: &mut Model, controller: &ControllerEntry) -> Result<()> {
    if let Some(values) = controller.fixed_values() {
        let actuation = fixed_actuation(values)?;
        for wire in &mut model.roles.actuators {
            if let Some(value) = actuation.get(wire.role) {
                wire.initial = value.clamp(wire.min, wire.max);
            }
        }
    }
    Ok(())
}

/// The policy a controller entry names, with its label for reports.
pub fn policy(
    entry: &ControllerEntry,
    model: &Model,
    forecast: Option<&HourlyTemperature>,
) -> Result<(Box<dyn Policy>, String)> {
    Ok(match entry {
        ControllerEntry::RuleBased => (Box::new(RuleBased::default()), "rule-based".into()),
        ControllerEntry::RuleBasedSetback { occupied_f, unoccupied_f, hvac_hours } => {
            let mut setback = RuleBasedSetback::default();
            if let Some([heating, cooling]) = *occupied_f {
                (setback.occupied.heating_f, setback.occupied.cooling_f) = (heating, cooling);
            }
            if let Some([heating, cooling]) = *unoccupied_f {
                setback.unoccupied_f = (heating, cooling);
            }
            if let Some([start, end]) = *hvac_hours {
                setback.hvac_hours = OfficeHours { start_hour: start, end_hour: end };
            }
            (Box::new(setback), "setback".into())
        }
        ControllerEntry::Fixed { values } => {
            (Box::new(FixedPolicy(fixed_actuation(values)?)), format!("fixed ({})", values_label(values)))
        }
        ControllerEntry::Setback { occupied, unoccupied, occupied_hours: [start, end] } => {
            let setback =
                Setback { occupied: occupied.clone(), unoccupied: unoccupied.clone(), occupied_hours: (*start, *end) };
            let layout = model.session_spec().layout();
            (Box::new(InWireOrder::new(setback, &model.roles, &layout)?), "setback".into())
        }
        ControllerEntry::Holding { values, controller } => {
            let (inner, label) = policy(controller, model, forecast)?;
            let held = fixed_actuation(values)?;
            (Box::new(Holding { inner, held }), format!("{label}, holding {}", values_label(values)))
        }
        ControllerEntry::WindowLockout {
            min_outdoor_c,
            heating_margin_k,
            contact_heating_c,
            prevailing_min_c,
            controller,
        } => {
            ensure!(min_outdoor_c.is_finite(), "the window lockout must be a temperature in °C, not {min_outdoor_c}");
            for (value, what) in [
                (heating_margin_k, "the window lockout's margin must be a temperature difference in K"),
                (contact_heating_c, "the window contact's heating setpoint must be a temperature in °C"),
                (prevailing_min_c, "the heating season's lockout must be a temperature in °C"),
            ] {
                ensure!(value.is_none_or(f64::is_finite), "{what}, not {value:?}");
            }
            let (inner, label) = policy(controller, model, forecast)?;
            let lockout = WindowLockout {
                min_outdoor_c: *min_outdoor_c,
                heating_margin_k: *heating_margin_k,
                contact_heating_c: *contact_heating_c,
                prevailing_min_c: *prevailing_min_c,
            };
            let margin = heating_margin_k.map(|k| format!(" or within {k} K of heating")).unwrap_or_default();
            let contact = contact_heating_c.map(|c| format!(", heating at {c} °C while open")).unwrap_or_default();
            let season =
                prevailing_min_c.map(|c| format!(" or while the last 24 h averaged under {c} °C")).unwrap_or_default();
            (
                Box::new(LockedWindow { inner, guard: WindowGuard::new(lockout) }),
                format!("{label}, window locked out below {min_outdoor_c} °C{season}{margin}{contact}"),
            )
        }
        ControllerEntry::DaylightDimming { target_lux, controller } => {
            ensure!(
                target_lux.is_finite() && *target_lux >= 0.0,
                "daylight dimming needs an illuminance in lux, not {target_lux}"
            );
            let (inner, label) = policy(controller, model, forecast)?;
            let dimming = DaylightDimming { target_lux: *target_lux, design_lux: model.design_illuminance_lux };
            let dimmed =
                DaylightDimmed { inner, dimming, hours: OfficeHours::default(), reading: DaylightReading::default() };
            (Box::new(dimmed), format!("{label}, lights dimmed to {target_lux} lux with daylight"))
        }
        ControllerEntry::HeatingSetback { cap_c, controller } => {
            ensure!(cap_c.is_finite(), "the heating setback must be a temperature in °C, not {cap_c}");
            let (inner, label) = policy(controller, model, forecast)?;
            let setback = HeatingSetback::with_cap(*cap_c);
            (Box::new(CappedHeating { inner, setback }), format!("{label}, {setback}"))
        }
        ControllerEntry::Agent { checkpoint, rule_branches } => match AGENT_LOADER.get() {
            Some(load) => load(checkpoint, rule_branches, model, forecast)?,
            None => bail!(
                "a trained agent ({}) needs the octopus-agents binary, which links libtorch; this one does not",
                checkpoint.display()
            ),
        },
    })
}

/// `role=value,role=value`, for a controller's label.
fn values_label(values: &BTreeMap<String, f64>) -> String {
    values.iter().map(|(role, value)| format!("{role}={value}")).collect::<Vec<_>>().join(",")
}

/// Loads a trained agent's checkpoint as a greedy policy for `model`, the
/// branches named handed to the rule book, with its label for reports.
pub type AgentLoader = fn(&Path, &[String], &Model, Option<&HourlyTemperature>) -> Result<(Box<dyn Policy>, String)>;

/// This crate links no libtorch, so it knows no agent: `octopus-agents`
/// registers its loader at start-up, and the `octopus` binary hands every
/// command that needs one to that binary before it gets here.
static AGENT_LOADER: OnceLock<AgentLoader> = OnceLock::new();

/// Lets `ControllerEntry::Agent` run; the first registration stays.
pub fn register_agent_loader(load: AgentLoader) {
    let _ = AGENT_LOADER.set(load);
}

/// One co-simulation of a building, as `octopus run` does it.
pub struct Simulation {
    pub config: ConfigFile,
    pub model: Model,
    /// A bundled weather name or an EPW path.
    pub weather: String,
    /// This run's variation of the weather file and its seed (training
    /// episodes, held-out evaluation); None runs the file as it is.
    pub weather_variation: Option<(octopus_weather::Variation, u64)>,
    pub period: Option<String>,
    pub dir: PathBuf,
    pub energyplus: Option<PathBuf>,
    pub record: Option<octopus_cosim::trace::Recording>,
    pub connect_timeout_s: Option<f64>,
    pub read_timeout_s: Option<f64>,
}

/// What a simulation produced.
pub struct Outcome<P> {
    pub controller: BuildingController<P>,
    pub session: octopus_cosim::SessionSummary,
    pub dir: PathBuf,
    pub weather_label: String,
    pub controller_label: String,
    pub period: Period,
    pub energyplus: EnergyPlus,
    pub timing: Timing,
}

impl<P> Outcome<P> {
    /// The run period as reports name it (`January 2017`).
    pub fn period_label(&self) -> String {
        self.period.label()
    }
}

/// Where a run's wall time went, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timing {
    /// Ours, before EnergyPlus starts: EnergyPlus and the validator found,
    /// the weather read, the model copied and its names checked.
    pub prepare_s: f64,
    /// EnergyPlus's start-up until it connects (the variables.cfg check,
    /// its input processing and the first warm-up day).
    pub until_connected_s: f64,
    /// The session: warm-up and every exchange.
    pub session_s: f64,
    /// From the end of the simulation to EnergyPlus's exit.
    pub after_session_s: f64,
    /// `bcvtb` or `api`.
    pub transport: &'static str,
    /// The CPU the exchange was kept on, if it was pinned.
    pub pinned_cpu: Option<usize>,
    /// Why it was pinned or not.
    pub pin_reason: &'static str,
    /// How a step was handed over: `socket`, `spin` or `sleep`.
    pub handoff: &'static str,
}

impl Timing {
    /// A run's timing: `prepare_s` of ours before EnergyPlus, then the runner's report.
    pub fn of(prepare_s: f64, report: &octopus_cosim::RunReport, prepared: &Prepared) -> Timing {
        let pinning = pinning(prepared.config.energyplus.pin.unwrap_or_default());
        Timing {
            prepare_s,
            until_connected_s: report.until_connected.as_secs_f64(),
            session_s: report.summary.wall.as_secs_f64(),
            after_session_s: report.after_session.as_secs_f64(),
            transport: prepared.transport.name(),
            pinned_cpu: pinning.cpu,
            pin_reason: pinning.reason,
            handoff: report.handoff,
        }
    }
}

/// Where the exchange runs: on one CPU (`cpu`), with a learner kept on the
/// `others`, or wherever the kernel puts it.
#[derive(Debug, Clone, PartialEq)]
pub struct Pinning {
    pub cpu: Option<usize>,
    pub others: Vec<usize>,
    pub reason: &'static str,
}

/// The pinning `choice` makes on this machine, decided once a process: on
/// `auto`, a round trip between two threads on one CPU and across two
/// decides (see `octopus_cosim::affinity::probe`).
pub fn pinning(choice: PinChoice) -> Pinning {
    use octopus_cosim::affinity;
    static AUTO: OnceLock<Pinning> = OnceLock::new();
    let cpus = affinity::allowed_cpus();
    let (Some(&first), Some(&cpu)) = (cpus.first(), cpus.last()) else {
        return Pinning { cpu: None, others: cpus, reason: "no CPU set to read" };
    };
    let others: Vec<usize> = cpus.iter().copied().filter(|&c| c != cpu).collect();
    let pinned = |reason| Pinning { cpu: Some(cpu), others: others.clone(), reason };
    match choice {
        PinChoice::Off => Pinning { cpu: None, others: cpus.clone(), reason: "off" },
        PinChoice::On => pinned("on"),
        PinChoice::Auto => AUTO
            .get_or_init(|| {
                if cpus.len() < 2 {
                    return Pinning { cpu: None, others: cpus.clone(), reason: "one CPU" };
                }
                // On a thread of its own: the probe pins the thread it runs on.
                let probe = std::thread::spawn(move || affinity::probe(cpu, first)).join().ok().flatten();
                tracing::info!(?probe, "the exchange's round trip, on one CPU and across two");
                match probe {
                    Some(probe) if probe.pinning_helps() => pinned("auto: crossing CPUs is slow here"),
                    Some(_) => {
                        Pinning { cpu: None, others: cpus.clone(), reason: "auto: crossing CPUs costs little here" }
                    }
                    None => Pinning { cpu: None, others: cpus.clone(), reason: "auto: threads cannot be pinned here" },
                }
            })
            .clone(),
    }
}

/// A simulation made ready: EnergyPlus found, the controllable copy written
/// in memory, the run period fixed.
pub struct Prepared {
    pub energyplus: EnergyPlus,
    pub transport: Transport,
    python: PathBuf,
    copy: String,
    pub period: Period,
    /// The EPW EnergyPlus runs on (a varied copy beside the run folder when
    /// the weather is varied).
    pub weather: PathBuf,
    pub weather_label: String,
    /// The weather file's hourly dry bulb, for the one-hour-ahead state item.
    pub forecast: HourlyTemperature,
    pub model: Model,
    pub config: ConfigFile,
    dir: PathBuf,
    record: Option<octopus_cosim::trace::Recording>,
    connect_timeout_s: Option<f64>,
    read_timeout_s: Option<f64>,
}

impl Prepared {
    /// What a building controller needs for this run.
    pub fn setup(&self) -> Result<BuildingSetup> {
        building_setup(&self.model, &self.config, &self.period)
    }
}

/// What a building controller needs of the model, the reward and the period.
pub fn building_setup(model: &Model, config: &ConfigFile, period: &Period) -> Result<BuildingSetup> {
    Ok(BuildingSetup {
        roles: model.roles.clone(),
        reward: config.reward.build()?,
        design_illuminance_lux: model.design_illuminance_lux,
        start: period.begin.and_hms_opt(0, 0, 0).expect("midnight exists"),
        kpi_site: model.kpi_site.clone(),
    })
}

/// Finds EnergyPlus and the validator and writes the model's controllable
/// copy (in memory), with `warm_up` as the actuators' warm-up values.
pub async fn prepare(simulation: Simulation, warm_up: Option<&ControllerEntry>) -> Result<Prepared> {
    let Simulation {
        config,
        mut model,
        weather,
        weather_variation,
        period,
        dir,
        energyplus,
        record,
        connect_timeout_s,
        read_timeout_s,
    } = simulation;
    if let Some(controller) = warm_up {
        warm_up_at_fixed_values(&mut model, controller)?;
    }
    config::check_weather(&weather)?;
    let (mut weather, mut weather_label) = config::weather(&weather, &config::project_root());
    let mut epw = weather_file(&weather)?;
    if let Some((variation, seed)) = weather_variation {
        epw = Arc::new(variation.apply(&epw, seed));
        let varied = dir.with_extension("epw");
        if let Some(parent) = varied.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        epw.write(&varied).context("cannot write the varied weather file")?;
        weather = varied;
        weather_label = format!("{weather_label}, varied (seed {seed})");
    }
    let forecast = HourlyTemperature(epw.dry_bulb());
    let explicit = energyplus.as_deref().or(config.energyplus.path.as_deref());
    let energyplus = EnergyPlus::locate(explicit).await?;
    tracing::info!(binary = %energyplus.binary.display(), version = %energyplus.version, found_by = energyplus.found_by, "found EnergyPlus");
    let python = locate_validator_python()?;
    let choice = config.energyplus.transport.unwrap_or(TransportChoice::Bcvtb);
    let transport = transport(choice, &energyplus, &model, record.is_some())?;
    let (copy, period) = controllable_model(
        &model,
        period.as_deref(),
        Some(&energyplus),
        config.energyplus.keep_output.unwrap_or(false),
        transport.interface(),
    )?;
    Ok(Prepared {
        energyplus,
        transport,
        python,
        copy,
        period,
        weather,
        weather_label,
        forecast,
        model,
        config,
        dir,
        record,
        connect_timeout_s,
        read_timeout_s,
    })
}

/// Whether a run has the machine to itself (`run`, `eval`, `compare`), or
/// shares it with a learner or the Python caller (training, the
/// environment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Company {
    Alone,
    Shared,
}

/// How long an end of the API's exchange spins for the other's turn before
/// it sleeps, when the two have CPUs of their own: longer than nearly every
/// zone step of EnergyPlus's (tens of µs), so that sleeping, and a wake-up
/// across CPUs, is for start-up and warm-up.
const SPIN: std::time::Duration = std::time::Duration::from_millis(2);

/// Where the session thread and EnergyPlus run, and how the API's ends hand over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Placement {
    session_cpu: Option<usize>,
    /// None: EnergyPlus inherits the session's CPU.
    energyplus_cpu: Option<usize>,
    waiting: octopus_cosim::api::Waiting,
}

/// Pinned and through the API, a run alone takes two CPUs, EnergyPlus one
/// and the session the other, each end spinning while the other works;
/// else both ends share the pinned CPU (the learner or the Python caller
/// has the others) and sleep between turns.
fn placement(pinning: &Pinning, transport: &Transport, company: Company) -> Placement {
    use octopus_cosim::api::Waiting;
    let shared_cpu = Placement { session_cpu: pinning.cpu, energyplus_cpu: None, waiting: Waiting::Sleep };
    match (pinning.cpu, pinning.others.first(), transport, company) {
        (Some(cpu), Some(&other), Transport::Api { .. }, Company::Alone) => {
            Placement { session_cpu: Some(other), energyplus_cpu: Some(cpu), waiting: Waiting::Spin(SPIN) }
        }
        _ => shared_cpu,
    }
}

/// Whether `error` is the controller's own failure (its policy failed with
/// no fallback to answer), not EnergyPlus's or the connection's: trying
/// the episode again would fail the same way.
pub fn the_controller_failed(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<octopus_cosim::SessionError>()
            .is_some_and(|session| matches!(session.kind, octopus_cosim::SessionErrorKind::Controller(_)))
    })
}

/// Spawns EnergyPlus on a prepared simulation and runs `controller` to the
/// end of the run period. The controller stays the caller's, whatever happens.
pub async fn execute<P: Policy>(
    prepared: &Prepared,
    controller: &mut BuildingController<P>,
    company: Company,
) -> Result<octopus_cosim::RunReport> {
    let config = &prepared.config;
    let pinning = pinning(config.energyplus.pin.unwrap_or_default());
    let placement = placement(&pinning, &prepared.transport, company);
    // The session runs on this thread (a current-thread runtime), and the
    // EnergyPlus (or API worker) spawned from it inherits its CPU unless
    // placed on one of its own.
    let _pinned = placement.session_cpu.and_then(PinnedThread::to);
    if let Transport::Api { worker, library, reporting } = &prepared.transport {
        let plan = octopus_cosim::api::ApiPlan {
            worker: worker.clone(),
            library: library.clone(),
            idf: prepared.copy.clone(),
            weather: prepared.weather.clone(),
            dir: prepared.dir.clone(),
            spec: prepared.model.session_spec(),
            reporting: reporting.clone(),
            session: session_options(
                config.timeouts.first_message_s,
                prepared.read_timeout_s.or(config.timeouts.read_s),
            )?,
            fault: injected_fault()?,
            waiting: placement.waiting,
            worker_cpu: placement.energyplus_cpu,
        };
        // The exchange blocks (or spins): this thread is the session's.
        return octopus_cosim::api::run_through_api(&plan, controller)
            .with_context(|| format!("run of {} in {} (through the API)", prepared.model.name, plan.dir.display()));
    }
    let connect = prepared.connect_timeout_s.or(config.timeouts.connect_s).unwrap_or(DEFAULT_CONNECT_TIMEOUT_S);
    let plan = RunPlan {
        idf: ModelInput::Copy(prepared.copy.clone()),
        weather: prepared.weather.clone(),
        dir: prepared.dir.clone(),
        wiring: wiring(&prepared.model, config, Some(prepared.energyplus.version)),
        connect_timeout: seconds(connect, "the connect timeout")?,
        session: session_options(config.timeouts.first_message_s, prepared.read_timeout_s.or(config.timeouts.read_s))?,
        record: prepared.record.clone(),
    };
    octopus_cosim::energyplus::run_energyplus(&prepared.energyplus, &plan, &prepared.python, controller)
        .await
        .with_context(|| format!("run of {} in {}", prepared.model.name, plan.dir.display()))
}

/// This thread on one CPU until dropped, then back where it was allowed.
pub struct PinnedThread(Vec<usize>);

impl PinnedThread {
    pub fn to(cpu: usize) -> Option<PinnedThread> {
        let before = octopus_cosim::affinity::allowed_cpus();
        match octopus_cosim::affinity::pin_current_thread(cpu) {
            Ok(()) => Some(PinnedThread(before)),
            Err(error) => {
                tracing::warn!(cpu, %error, "cannot pin the exchange");
                None
            }
        }
    }
}

impl Drop for PinnedThread {
    fn drop(&mut self) {
        let _ = octopus_cosim::affinity::pin_current_thread_to(&self.0);
    }
}

/// `OCTOPUS_INJECT_FAULT=abort@N`: abort inside EnergyPlus at exchange N of
/// a run through the API. For the tests of what a crash leaves behind.
fn injected_fault() -> Result<Option<octopus_cosim::api::Fault>> {
    let Some(value) = std::env::var_os("OCTOPUS_INJECT_FAULT") else { return Ok(None) };
    let value = value.to_string_lossy();
    let at = |prefix: &str| value.strip_prefix(prefix).and_then(|n| n.parse().ok());
    let fault = match (at("abort@"), at("nan@")) {
        (Some(at_exchange), _) => octopus_cosim::api::Fault::Abort { at_exchange },
        (_, Some(at_exchange)) => octopus_cosim::api::Fault::NonFinite { at_exchange },
        _ => bail!("OCTOPUS_INJECT_FAULT={value:?}: expected abort@EXCHANGE or nan@EXCHANGE"),
    };
    Ok(Some(fault))
}

/// Makes the model's controllable copy, spawns EnergyPlus on it and runs the
/// controller to the end of the run period.
pub async fn simulate(simulation: Simulation, controller: ControllerEntry) -> Result<Outcome<Box<dyn Policy>>> {
    let started = std::time::Instant::now();
    let prepared = prepare(simulation, Some(&controller)).await?;
    let (policy, controller_label) = policy(&controller, &prepared.model, Some(&prepared.forecast))?;
    let mut controller = prepared.config.with_fallback(BuildingController::new(prepared.setup()?, policy));
    let prepare_s = started.elapsed().as_secs_f64();
    let report = execute(&prepared, &mut controller, Company::Alone).await?;
    let timing = Timing::of(prepare_s, &report, &prepared);
    tracing::info!(?timing, "run timing");
    Ok(Outcome {
        controller,
        session: report.summary,
        dir: report.dir,
        weather_label: prepared.weather_label,
        controller_label,
        period: prepared.period,
        energyplus: prepared.energyplus,
        timing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use octopus_cosim::api::Waiting;

    /// Guards the walk over wrappers: `--set … --heating-setback` dropped the
    /// fixed warm-up, which the other rules kept.
    #[test]
    fn fixed_values_are_the_warm_ups_under_every_rule() {
        let model = config::load_model(&config::project_root().join(config::DEFAULT_MODEL)).unwrap();
        let held = || ControllerEntry::Holding {
            values: [("window_opening".to_owned(), 0.5)].into(),
            controller: Box::new(ControllerEntry::RuleBased),
        };
        let wrapped = |rule: &str, inner: ControllerEntry| {
            let controller = Box::new(inner);
            match rule {
                "heating setback" => ControllerEntry::HeatingSetback { cap_c: 16.0, controller },
                "window lockout" => ControllerEntry::WindowLockout {
                    min_outdoor_c: 15.0,
                    heating_margin_k: None,
                    contact_heating_c: None,
                    prevailing_min_c: None,
                    controller,
                },
                "daylight dimming" => ControllerEntry::DaylightDimming { target_lux: 500.0, controller },
                other => unreachable!("{other}"),
            }
        };
        let cases = [
            ("held", held()),
            ("heating setback", wrapped("heating setback", held())),
            ("window lockout", wrapped("window lockout", held())),
            ("daylight dimming", wrapped("daylight dimming", held())),
            ("all three", wrapped("daylight dimming", wrapped("window lockout", wrapped("heating setback", held())))),
        ];
        for (label, controller) in cases {
            let mut warmed = model.clone();
            warm_up_at_fixed_values(&mut warmed, &controller).unwrap();
            let window =
                warmed.roles.actuators.iter().find(|a| a.role == octopus_building::Actuator::WindowOpening).unwrap();
            assert_eq!(window.initial, 0.5, "{label}");
        }
    }

    #[test]
    fn a_run_alone_through_the_api_takes_two_cpus_and_spins_and_every_other_shares_one_and_sleeps() {
        let api = Transport::Api { worker: "w".into(), library: "l".into(), reporting: Vec::new() };
        let pinned = Pinning { cpu: Some(1), others: vec![0], reason: "on" };
        let one_cpu = Pinning { cpu: Some(0), others: vec![], reason: "on" };
        let unpinned = Pinning { cpu: None, others: vec![0, 1], reason: "off" };
        let spin = Placement { session_cpu: Some(0), energyplus_cpu: Some(1), waiting: Waiting::Spin(SPIN) };
        let shared = |cpu| Placement { session_cpu: cpu, energyplus_cpu: None, waiting: Waiting::Sleep };
        let cases = [
            (&pinned, &api, Company::Alone, spin),
            (&pinned, &api, Company::Shared, shared(Some(1))),
            (&pinned, &Transport::Bcvtb, Company::Alone, shared(Some(1))),
            (&one_cpu, &api, Company::Alone, shared(Some(0))),
            (&unpinned, &api, Company::Alone, shared(None)),
        ];
        for (pinning, transport, company, expected) in cases {
            assert_eq!(
                placement(pinning, transport, company),
                expected,
                "{pinning:?} {} {company:?}",
                transport.name()
            );
        }
    }
}
