//! An episode driven from outside, one zone time step per call: the core of
//! the Python environment (`crates/gym`, `octopus_gym`).
//!
//! The co-simulation is the one every command runs (`simulation::prepare`
//! and `execute`: the model's controllable copy, the BCVTB server, EnergyPlus
//! spawned and watched, the building controller's reward and metrics). It
//! runs on a thread of its own, because EnergyPlus drives the exchange and
//! the caller drives the steps; the policy it asks, [`CallerPolicy`], hands each
//! exchange to the caller and waits for the caller's action. Nothing here
//! knows Python.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context as _, Result};
use chrono::NaiveDateTime;
use octopus_building::{
    ActionSpace, Actuation, AgentRules, BuildingController, Context, Policy, RewardTerms, StateEncoder, StateItem,
    StepMeasures,
};
use octopus_control::ControlError;
use octopus_cosim::EnergyPlus;
use serde::Deserialize;

use crate::config::{self, action_config, load_model, parse_period, ConfigFile, Model, RewardEntry, VariationEntry};
use crate::report::{self, RunInfo};
use crate::simulation::{execute, prepare, Simulation, Timing};
pub use octopus_building::{rules_of_state, Rules};

/// What the environment is built on: the keyword arguments of
/// `octopus_gym.OctopusEnv`, read at the edge as one serde struct.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// A model description (TOML); the bundled office by default.
    pub model: Option<PathBuf>,
    /// A bundled weather name or an EPW path; Chicago by default.
    pub weather: Option<String>,
    /// A month or `M/D-M/D`; the IDF's run period by default, as `run`.
    pub period: Option<String>,
    /// The state items by name; the paper's fifteen by default.
    pub state: Option<Vec<String>>,
    /// Earlier steps in the observation, besides the current one.
    pub history: usize,
    /// Levels per branch (hvac, lighting, blind, window), as `[training]`.
    pub levels: Option<[usize; 4]>,
    /// The window branch's opening range, as `[training] window_range`.
    pub window_range: Option<[f64; 2]>,
    /// As `[reward]`.
    pub reward: RewardEntry,
    /// As `[training.weather_variation]`; None runs the weather file as it is.
    pub weather_variation: Option<VariationEntry>,
    /// An EnergyPlus binary; found as `run` finds it by default.
    pub energyplus: Option<PathBuf>,
    /// Where the episodes' folders go; a fresh temporary folder by default.
    pub workdir: Option<PathBuf>,
    /// Keep the episodes' folders (EnergyPlus's output, the run's table row
    /// and steps) instead of removing them.
    pub keep_output: bool,
    pub action_space: ActionKind,
    /// Observations as the Octopus agents see them, each item min-max
    /// normalised to [0, 1], instead of in physical units.
    pub normalized_observation: bool,
    /// The rules the Octopus agents act under, as `[training.rules]`
    /// (either form), checked as `train` checks them: by reading them.
    pub rules: Rules,
    /// How EnergyPlus runs, as `--transport`: `auto` by default (through
    /// the API, in a worker process, where the EnergyPlus found has it).
    pub transport: Option<config::TransportChoice>,
}

/// The least a continuous action's cooling setpoint is above its heating
/// setpoint, K (see `Env::continuous_actuation`).
pub const MIN_DEADBAND_K: f64 = 0.1;

/// The two action spaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionKind {
    /// One level index per branch (the agents' branched space).
    #[default]
    Discrete,
    /// One value per actuator, in physical units. A heating setpoint less
    /// than [`MIN_DEADBAND_K`] below the cooling setpoint moves with it to
    /// their midpoint, that far apart.
    Continuous,
}

impl ActionKind {
    /// As `action_space` names it.
    pub fn name(self) -> &'static str {
        match self {
            ActionKind::Discrete => "discrete",
            ActionKind::Continuous => "continuous",
        }
    }
}

/// What one reset may change for its episode.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ResetOptions {
    pub weather: Option<String>,
    pub period: Option<String>,
    /// The weather variation's seed for this episode (with `weather_variation`).
    pub weather_seed: Option<u64>,
    /// The actuators' values during EnergyPlus's warm-up, one per actuator in
    /// physical units as a continuous action; the model's `initial` values
    /// by default. (`run --controller fixed` warms up at its fixed values.)
    pub warm_up: Option<Vec<f64>>,
}

/// The environment's spaces, as the Python front declares them.
#[derive(Debug, Clone, PartialEq)]
pub struct Spaces {
    /// The state items, newest frame first (`name`, then `name@-1`, … with history).
    pub state_names: Vec<String>,
    pub observation_low: Vec<f64>,
    pub observation_high: Vec<f64>,
    pub action_kind: ActionKind,
    /// The model's actuators by role name, in role order.
    pub action_names: Vec<String>,
    /// The discrete space's branches and their sizes.
    pub branch_names: Vec<String>,
    pub branch_sizes: Vec<usize>,
    /// The continuous space's bounds, per actuator.
    pub action_low: Vec<f64>,
    pub action_high: Vec<f64>,
}

/// One exchange as the caller sees it.
#[derive(Debug, Clone)]
pub struct StepView {
    /// Seconds since the start of the run period; the next action applies from here.
    pub time: f64,
    pub clock: NaiveDateTime,
    pub observation: Vec<f64>,
    /// The reward of the step that just ended, and what it measured; None
    /// at the exchange that starts the episode.
    pub reward: Option<RewardTerms>,
    pub measures: Option<StepMeasures>,
}

/// What a step returns.
#[derive(Debug, Clone)]
pub struct StepOutcome {
    pub view: StepView,
    /// The run period ended with this step (a truncation).
    pub truncated: bool,
    /// At the last step: the episode's summary, with `run --json`'s keys.
    pub episode: Option<serde_json::Value>,
}

/// Why a step or reset gave no outcome.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The caller's action does not fit the space; the episode goes on.
    #[error("{0}")]
    Action(String),
    /// The caller asked to stop waiting (a KeyboardInterrupt); the episode is ended.
    #[error("interrupted; the episode was ended")]
    Interrupted,
    #[error("{0:#}")]
    Other(#[from] anyhow::Error),
}

/// The caller's choice, one step.
enum Reply {
    Act(Actuation),
    Stop,
}

/// What the episode's thread tells the caller.
enum Event {
    /// The episode is prepared: its run period's last exchange, seconds.
    EndTime(f64),
    Step(StepView),
    Ended(std::result::Result<serde_json::Value, String>),
}

/// The policy the co-simulation asks: each exchange goes to the caller, and
/// the caller's action comes back through the rules.
struct CallerPolicy {
    encoder: StateEncoder,
    /// Each value's physical bounds, when the caller wants physical units
    /// (the encoder normalises to [0, 1]).
    physical: Option<Vec<(f64, f64)>>,
    rules: AgentRules,
    events: mpsc::Sender<Event>,
    replies: mpsc::Receiver<Reply>,
    /// Set when the episode is ended from outside: a transport blocked on
    /// a stalled EnergyPlus asks it, and ends the run at once.
    stop: Arc<AtomicBool>,
}

impl Policy for CallerPolicy {
    fn cancelled(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn act(&mut self, context: &Context<'_>) -> std::result::Result<Actuation, ControlError> {
        let mut observation = self.encoder.push(&context.observation, context.clock);
        if let Some(bounds) = &self.physical {
            for (value, &(low, high)) in observation.iter_mut().zip(bounds) {
                *value = (low + *value * (high - low)).clamp(low, high);
            }
        }
        let view = StepView {
            time: context.time,
            clock: context.clock,
            observation,
            reward: context.reward,
            measures: context.measures,
        };
        let closed = || ControlError::new("the environment was closed before the end of the run period");
        self.events.send(Event::Step(view)).map_err(|_| closed())?;
        match receive_soon(&self.replies, None) {
            Ok(Reply::Act(chosen)) => self.rules.apply(context, &chosen),
            Ok(Reply::Stop) | Err(_) => Err(closed()),
        }
    }
}

/// A running episode: its thread, and the two ends of the exchange with the caller.
struct Episode {
    replies: mpsc::Sender<Reply>,
    events: mpsc::Receiver<Event>,
    /// Fires when the episode must end without its EnergyPlus answering
    /// (one that hangs before it connects).
    cancel: Option<tokio::sync::oneshot::Sender<()>>,
    /// [`CallerPolicy::stop`], for the API's blocking exchange, which the
    /// cancel above cannot interrupt.
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    dir: PathBuf,
    /// The time stamp of the run period's last exchange, seconds.
    end_time: f64,
    /// A step was handed out and not answered yet.
    waiting_for_action: bool,
}

impl Episode {
    /// Ends the episode and its EnergyPlus, and waits for both.
    fn end(&mut self) {
        let _ = self.replies.send(Reply::Stop);
        let Some(thread) = self.thread.take() else { return };
        // An EnergyPlus that is simulating sends its next exchange within
        // milliseconds, the caller's policy answers it with the stop, and the runner
        // kills and reaps EnergyPlus; one that never does is cancelled. An
        // interrupted episode (the stop already asked) gets no grace: its
        // step may be hung.
        let grace = if self.stop.load(Ordering::Relaxed) { Duration::ZERO } else { Duration::from_secs(2) };
        let deadline = std::time::Instant::now() + grace;
        while !thread.is_finished() && std::time::Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        self.stop.store(true, Ordering::Relaxed);
        if let Some(cancel) = self.cancel.take() {
            let _ = cancel.send(());
        }
        let _ = thread.join();
    }
}

/// The environment: a model made ready, and at most one episode at a time.
pub struct Env {
    config: ConfigFile,
    model: Model,
    weather: String,
    period: Option<String>,
    items: Vec<StateItem>,
    history: usize,
    space: ActionSpace,
    action_kind: ActionKind,
    normalized: bool,
    rules: Rules,
    variation: Option<octopus_weather::Variation>,
    energyplus: EnergyPlus,
    workdir: PathBuf,
    /// The temporary folder the environment made itself, removed with it.
    own_workdir: Option<tempfile::TempDir>,
    keep_output: bool,
    episodes: u64,
    episode: Option<Episode>,
    /// The step after the last was asked for: only a reset helps.
    ended: bool,
}

impl Env {
    /// Reads the model, finds EnergyPlus and checks every setting, so that
    /// a wrong one fails here with the text the command line gives.
    pub fn new(env: EnvConfig) -> Result<Env> {
        let model_path = match &env.model {
            Some(named) => config::resolve_model(named)?,
            None => config::project_root().join(config::DEFAULT_MODEL),
        };
        let model = load_model(&model_path)?;
        let mut config = ConfigFile { reward: env.reward.clone(), ..ConfigFile::default() };
        config.reward.build()?;
        config.energyplus.keep_output = Some(env.keep_output);
        // Through the API where this EnergyPlus has it, as `train` runs.
        config.energyplus.transport = Some(env.transport.unwrap_or(config::TransportChoice::Auto));
        let training = config::TrainingEntry::default();
        let names =
            env.state.clone().unwrap_or_else(|| StateItem::paper().iter().map(|i| i.name().to_owned()).collect());
        let items = config::state_items(&names)?;
        StateEncoder::new(&model.roles, &items, env.history)?;
        let levels = env.levels.unwrap_or(training.levels);
        let actions = action_config(&training.branches, levels, env.window_range.unwrap_or(training.window_range))?;
        let space = ActionSpace::new(actions, &model.roles);
        let variation = match &env.weather_variation {
            Some(entry) => entry.variation()?,
            None => None,
        };
        if let Some(period) = &env.period {
            parse_period(period)?;
        }
        let weather = env.weather.clone().unwrap_or_else(|| model.default_weather.clone());
        // What `run` would refuse, refused here first.
        config::check_weather(&weather)?;
        let energyplus = runtime()?.block_on(EnergyPlus::locate(env.energyplus.as_deref()))?;
        let (workdir, own_workdir) = match &env.workdir {
            Some(dir) => {
                std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
                (dir.clone(), None)
            }
            None => {
                let dir =
                    tempfile::Builder::new().prefix("octopus-env-").tempdir().context("cannot make a work folder")?;
                (dir.path().to_owned(), Some(dir))
            }
        };
        Ok(Env {
            config,
            model,
            weather,
            period: env.period,
            items,
            history: env.history,
            space,
            action_kind: env.action_space,
            normalized: env.normalized_observation,
            rules: env.rules,
            variation,
            energyplus,
            workdir,
            own_workdir,
            keep_output: env.keep_output,
            episodes: 0,
            episode: None,
            ended: false,
        })
    }

    pub fn spaces(&self) -> Spaces {
        let encoder = StateEncoder::new(&self.model.roles, &self.items, self.history).expect("checked in new");
        let items = encoder.items();
        let frames = self.history + 1;
        let mut state_names = Vec::new();
        let (mut low, mut high) = (Vec::new(), Vec::new());
        for frame in 0..frames {
            for item in &items {
                state_names.push(if frame == 0 { item.name().to_owned() } else { format!("{}@-{frame}", item.name()) });
                let (l, h) = if self.normalized { (0.0, 1.0) } else { item.bounds() };
                low.push(l);
                high.push(h);
            }
        }
        let actions: Vec<_> = self.model.roles.actions().collect();
        Spaces {
            state_names,
            observation_low: low,
            observation_high: high,
            action_kind: self.action_kind,
            action_names: actions.iter().map(|a| a.role.name().to_owned()).collect(),
            branch_names: self.space.branches.iter().map(|(branch, _)| branch.name().to_owned()).collect(),
            branch_sizes: self.space.sizes(),
            action_low: actions.iter().map(|a| a.min).collect(),
            action_high: actions.iter().map(|a| a.max).collect(),
        }
    }

    /// The folder the episodes go to.
    pub fn workdir(&self) -> &Path {
        &self.workdir
    }

    /// The running episode's folder, if any.
    pub fn episode_dir(&self) -> Option<&Path> {
        self.episode.as_ref().map(|e| e.dir.as_path())
    }

    /// Ends any episode and starts a fresh one, up to its first exchange.
    /// `interrupted` is asked while waiting; when it says so the episode is
    /// ended and [`EnvError::Interrupted`] returned.
    pub fn reset(
        &mut self,
        options: &ResetOptions,
        interrupted: &mut dyn FnMut() -> bool,
    ) -> std::result::Result<StepView, EnvError> {
        self.end_episode();
        self.ended = false;
        self.episodes += 1;
        let period = options.period.clone().or_else(|| self.period.clone());
        if let Some(period) = &period {
            parse_period(period)?;
        }
        let weather = options.weather.clone().unwrap_or_else(|| self.weather.clone());
        // What `run` would refuse, refused here first.
        config::check_weather(&weather)?;
        let dir = self.workdir.join(format!("episode-{:04}", self.episodes));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).with_context(|| format!("cannot clear {}", dir.display()))?;
        }
        let weather_variation = match (self.variation, options.weather_seed) {
            (Some(variation), seed) => Some((variation, seed.unwrap_or(self.episodes))),
            (None, Some(_)) => {
                return Err(
                    anyhow::anyhow!("weather_seed needs weather_variation: the weather file runs as it is").into()
                )
            }
            (None, None) => None,
        };
        let mut model = self.model.clone();
        if let Some(values) = &options.warm_up {
            let actuation = match continuous_actuation(&self.model.roles, values) {
                Ok(actuation) => actuation,
                Err(EnvError::Action(error)) => return Err(anyhow::anyhow!("warm_up: {error}").into()),
                Err(error) => return Err(error),
            };
            for wire in &mut model.roles.actuators {
                wire.initial = actuation.get(wire.role).expect("one value per actuator");
            }
        }
        let simulation = Simulation {
            config: self.config.clone(),
            model,
            weather,
            weather_variation,
            period,
            dir: dir.clone(),
            energyplus: Some(self.energyplus.binary.clone()),
            record: None,
            connect_timeout_s: None,
            read_timeout_s: None,
        };
        let encoder = StateEncoder::new(&self.model.roles, &self.items, self.history).expect("checked in new");
        let rules = self.rules.agent_rules(self.model.design_illuminance_lux);
        let physical = (!self.normalized).then(|| {
            let items = encoder.items();
            (0..=self.history).flat_map(|_| items.iter().map(|item| item.bounds())).collect()
        });
        let (event_sender, events) = mpsc::channel();
        let (replies, reply_receiver) = mpsc::channel();
        let (cancel, cancelled) = tokio::sync::oneshot::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let stop_asked = stop.clone();
        let model_name = self.model.name.clone();
        let keep_output = self.keep_output;
        let thread = std::thread::Builder::new()
            .name("octopus-env".into())
            .spawn(move || {
                let caller = CallerPolicy {
                    encoder,
                    physical,
                    rules,
                    events: event_sender.clone(),
                    replies: reply_receiver,
                    stop: stop_asked,
                };
                let result = runtime().and_then(|runtime| {
                    runtime.block_on(async move {
                        tokio::select! {
                            result = episode(simulation, &model_name, keep_output, caller) => result,
                            _ = cancelled => Err(anyhow::anyhow!("the episode was cancelled")),
                        }
                    })
                });
                let _ = event_sender.send(Event::Ended(result.map_err(|error| format!("{error:#}"))));
            })
            .context("cannot start the episode's thread")?;
        self.episode = Some(Episode {
            replies,
            events,
            cancel: Some(cancel),
            stop,
            thread: Some(thread),
            dir,
            end_time: f64::INFINITY,
            waiting_for_action: false,
        });
        match self.next_event(interrupted)? {
            Event::Step(view) => Ok(view),
            Event::EndTime(_) | Event::Ended(Ok(_)) => {
                Err(anyhow::anyhow!("the run period ended before its first step").into())
            }
            Event::Ended(Err(error)) => {
                self.end_episode();
                Err(anyhow::anyhow!(error).into())
            }
        }
    }

    /// Checks `action` against the space (discrete: one level index per
    /// branch; continuous: one value per actuator within its bounds).
    pub fn actuation(&self, action: &[f64]) -> std::result::Result<Actuation, EnvError> {
        actuation(self.action_kind, &self.space, &self.model.roles, action)
    }

    /// Applies `action` from the current exchange on and returns the next
    /// one: the run period's last is truncated, with the episode's summary.
    pub fn step(
        &mut self,
        action: &[f64],
        interrupted: &mut dyn FnMut() -> bool,
    ) -> std::result::Result<StepOutcome, EnvError> {
        if self.ended {
            return Err(
                anyhow::anyhow!("the episode has ended (its run period is over, or it failed): call reset()").into()
            );
        }
        if !self.episode.as_ref().is_some_and(|episode| episode.waiting_for_action) {
            return Err(anyhow::anyhow!("no episode is running: call reset() first").into());
        }
        let actuation = self.actuation(action)?;
        let episode = self.episode.as_mut().expect("checked above");
        episode.waiting_for_action = false;
        let _ = episode.replies.send(Reply::Act(actuation));
        let view = match self.next_event(interrupted)? {
            Event::Step(view) => view,
            Event::EndTime(_) => unreachable!("next_event keeps the end time"),
            Event::Ended(result) => {
                self.ended = true;
                self.end_episode();
                let error = match result {
                    Ok(_) => "EnergyPlus ended the run period early".to_owned(),
                    Err(error) => error,
                };
                return Err(anyhow::anyhow!(error).into());
            }
        };
        let episode = self.episode.as_mut().expect("a running episode");
        if view.time + 0.5 < episode.end_time {
            return Ok(StepOutcome { view, truncated: false, episode: None });
        }
        // The run period's last exchange: its answer is never applied, so it
        // is the previous action's, and the session ends cleanly.
        episode.waiting_for_action = false;
        let _ = episode.replies.send(Reply::Act(Actuation::default()));
        self.ended = true;
        let summary = loop {
            match self.next_event(interrupted)? {
                Event::EndTime(_) => {}
                Event::Step(_) => {
                    let episode = self.episode.as_mut().expect("a running episode");
                    episode.waiting_for_action = false;
                    let _ = episode.replies.send(Reply::Act(Actuation::default()));
                }
                Event::Ended(Ok(summary)) => break summary,
                Event::Ended(Err(error)) => {
                    self.end_episode();
                    return Err(anyhow::anyhow!(error).into());
                }
            }
        };
        self.end_episode();
        Ok(StepOutcome { view, truncated: true, episode: Some(summary) })
    }

    /// Waits for the episode's next event, asking `interrupted` every 50 ms.
    fn next_event(&mut self, interrupted: &mut dyn FnMut() -> bool) -> std::result::Result<Event, EnvError> {
        let episode = self.episode.as_mut().expect("a running episode");
        loop {
            match receive_soon(&episode.events, Some(Duration::from_millis(50))) {
                Ok(Event::EndTime(end_time)) => episode.end_time = end_time,
                Ok(Event::Step(view)) => {
                    episode.waiting_for_action = true;
                    return Ok(Event::Step(view));
                }
                Ok(ended) => return Ok(ended),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupted() {
                        // No grace for a step that may be hung: the
                        // transport ends the run as soon as it asks.
                        episode.stop.store(true, Ordering::Relaxed);
                        self.ended = true;
                        self.end_episode();
                        return Err(EnvError::Interrupted);
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Ok(Event::Ended(Err("the episode's thread ended without a word".into())))
                }
            }
        }
    }

    /// Ends the running episode, if any, and removes its folder unless kept.
    fn end_episode(&mut self) {
        if let Some(mut episode) = self.episode.take() {
            episode.end();
            if !self.keep_output {
                let _ = std::fs::remove_dir_all(&episode.dir);
                let _ = std::fs::remove_file(episode.dir.with_extension("epw"));
            }
        }
    }

    /// Ends any episode; the work folder is removed unless kept. Harmless twice.
    pub fn close(&mut self) {
        self.end_episode();
        self.ended = true;
        if let Some(dir) = self.own_workdir.take() {
            if self.keep_output {
                let _ = dir.keep();
            }
        }
    }
}

impl Drop for Env {
    fn drop(&mut self) {
        self.close();
    }
}

/// One episode on the episode's thread: prepared, run to the end of its
/// period, and summarised as `run --json` summarises a run.
async fn episode(
    simulation: Simulation,
    model_name: &str,
    keep_output: bool,
    mut caller: CallerPolicy,
) -> Result<serde_json::Value> {
    let started = std::time::Instant::now();
    let prepared = prepare(simulation, None).await?;
    // t = 0 is the period's first midnight, and its last exchange ends its last day.
    let _ = caller.events.send(Event::EndTime(prepared.period.days() as f64 * 86_400.0));
    caller.encoder.set_forecast(Some(prepared.forecast.clone()));
    // No fallback: the caller policy's error is the caller's stop (or its
    // absence), which must end the run, not be answered by the rule book.
    let mut controller = BuildingController::new(prepared.setup()?, caller).without_fallback();
    let prepare_s = started.elapsed().as_secs_f64();
    let report = execute(&prepared, &mut controller, crate::simulation::Company::Shared).await?;
    let timing = Timing::of(prepare_s, &report, &prepared);
    let period = prepared.period.label();
    let info = RunInfo {
        model: model_name,
        weather: &prepared.weather_label,
        period: &period,
        controller: "octopus_gym (actions from Python)",
        mode: "env",
        energyplus: Some(prepared.energyplus.version.to_string()),
        dir: &report.dir,
        timing: Some(timing),
    };
    let summary = controller.summary();
    if keep_output {
        report::write(&report.dir, &info, &summary, &report.summary, &controller.setup().roles, controller.records())?;
    }
    Ok(report::summary_json(&info, &summary, &report.summary))
}

/// `action` checked against the space of `kind` (discrete: one level index
/// per branch of `space`; continuous: one value per actuator of `roles`
/// within its bounds).
fn actuation(
    kind: ActionKind,
    space: &ActionSpace,
    roles: &octopus_building::RoleMap,
    action: &[f64],
) -> std::result::Result<Actuation, EnvError> {
    let spaces_len = match kind {
        ActionKind::Discrete => space.branches.len(),
        ActionKind::Continuous => roles.actions().count(),
    };
    if action.len() != spaces_len {
        return Err(EnvError::Action(format!(
            "the action has {} values; this environment's {} space takes {spaces_len}",
            action.len(),
            kind.name()
        )));
    }
    match kind {
        ActionKind::Discrete => {
            let mut indices = Vec::with_capacity(action.len());
            for ((branch, levels), &value) in space.branches.iter().zip(action) {
                if value.fract() != 0.0 || !(0.0..levels.count as f64).contains(&value) {
                    return Err(EnvError::Action(format!(
                        "the action is outside the space: {} = {value} is not a level index from 0 to {}",
                        branch.name(),
                        levels.count - 1
                    )));
                }
                indices.push(value as usize);
            }
            Ok(space.actuation(&indices))
        }
        ActionKind::Continuous => continuous_actuation(roles, action),
    }
}

/// One value per action of `roles` (per actuator role), each within its bounds.
fn continuous_actuation(roles: &octopus_building::RoleMap, action: &[f64]) -> std::result::Result<Actuation, EnvError> {
    let actuators: Vec<_> = roles.actions().collect();
    if action.len() != actuators.len() {
        return Err(EnvError::Action(format!(
            "{} values given; the model has {} actuators ({})",
            action.len(),
            actuators.len(),
            actuators.iter().map(|a| a.role.name()).collect::<Vec<_>>().join(", ")
        )));
    }
    let mut actuation = Actuation::default();
    for (wire, &value) in actuators.into_iter().zip(action) {
        if !(wire.min..=wire.max).contains(&value) {
            return Err(EnvError::Action(format!(
                "the action is outside the space: {} = {value} is outside [{}, {}]",
                wire.role.name(),
                wire.min,
                wire.max
            )));
        }
        actuation.set(wire.role, value);
    }
    // EnergyPlus ends a run whose heating setpoint is above its cooling
    // setpoint (a fatal error of its dual-setpoint thermostat), and
    // half of a continuous space's setpoint pairs are such: the two
    // move to their midpoint, MIN_DEADBAND_K apart, so that every
    // action of the space is one the building can take.
    if let (Some(heating), Some(cooling)) = (actuation.heating_setpoint, actuation.cooling_setpoint) {
        if heating > cooling - MIN_DEADBAND_K {
            let middle = (heating + cooling) / 2.0;
            actuation.heating_setpoint = Some(middle - MIN_DEADBAND_K / 2.0);
            actuation.cooling_setpoint = Some(middle + MIN_DEADBAND_K / 2.0);
        }
    }
    Ok(actuation)
}

/// How long a side of the exchange with the caller keeps looking for the other's answer
/// before it sleeps: the caller's turn takes microseconds, EnergyPlus's a
/// fraction of a millisecond, and a sleeping thread woken from another CPU
/// costs tens of microseconds each time. Measured on Chicago's January with
/// the rule book in Python: 3,900 steps/s of session with blocking waits,
/// 4,450 with this, against `octopus run`'s 5,150.
const SPIN: Duration = Duration::from_micros(1000);

/// The next message within [`SPIN`] if it comes that soon, yielding the
/// CPU in between, else after blocking (for at most `timeout`).
fn receive_soon<T>(
    receiver: &mpsc::Receiver<T>,
    timeout: Option<Duration>,
) -> std::result::Result<T, mpsc::RecvTimeoutError> {
    let started = std::time::Instant::now();
    while started.elapsed() < SPIN {
        match receiver.try_recv() {
            Ok(message) => return Ok(message),
            Err(mpsc::TryRecvError::Disconnected) => return Err(mpsc::RecvTimeoutError::Disconnected),
            Err(mpsc::TryRecvError::Empty) => std::thread::yield_now(),
        }
    }
    match timeout {
        Some(timeout) => receiver.recv_timeout(timeout),
        None => receiver.recv().map_err(|_| mpsc::RecvTimeoutError::Disconnected),
    }
}

fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_current_thread().enable_all().build().context("cannot start a tokio runtime")
}

#[cfg(test)]
mod tests {
    use super::*;
    use octopus_building::{ActionConfig, ActuatorWire, Input, RoleMap};

    fn office_roles() -> RoleMap {
        let wire = |role, min, max| ActuatorWire { role, input: Input::Schedule("S".into()), min, max, initial: min };
        RoleMap {
            actuators: vec![
                wire(octopus_building::Actuator::HeatingSetpoint, 10.0, 32.0),
                wire(octopus_building::Actuator::CoolingSetpoint, 12.0, 35.0),
                wire(octopus_building::Actuator::Dimming, 0.0, 1.0),
                wire(octopus_building::Actuator::SlatAngle, 1.0, 180.0),
                wire(octopus_building::Actuator::WindowOpening, 0.0, 1.0),
            ],
            sensors: Vec::new(),
        }
    }

    #[test]
    fn actions_outside_the_space_are_refused_with_what_is_wrong() {
        let roles = office_roles();
        let space = ActionSpace::new(ActionConfig::default(), &roles);
        let cases: [(ActionKind, &[f64], &str); 8] = [
            (ActionKind::Discrete, &[0.0, 0.0, 0.0], "3 values; this environment's discrete space takes 4"),
            (ActionKind::Discrete, &[66.0, 0.0, 0.0, 0.0], "hvac = 66 is not a level index from 0 to 65"),
            (ActionKind::Discrete, &[-1.0, 0.0, 0.0, 0.0], "hvac = -1 is not a level index"),
            (ActionKind::Discrete, &[0.0, 0.5, 0.0, 0.0], "lighting = 0.5 is not a level index"),
            (ActionKind::Discrete, &[0.0, 0.0, f64::NAN, 0.0], "blind = NaN is not a level index"),
            (ActionKind::Continuous, &[21.0, 24.0, 1.0], "3 values; this environment's continuous space takes 5"),
            (ActionKind::Continuous, &[21.0, 24.0, 1.5, 90.0, 0.0], "dimming = 1.5 is outside [0, 1]"),
            (ActionKind::Continuous, &[21.0, 24.0, 1.0, f64::INFINITY, 0.0], "slat_angle = inf is outside [1, 180]"),
        ];
        for (kind, action, expected) in cases {
            match actuation(kind, &space, &roles, action) {
                Err(EnvError::Action(text)) => assert!(text.contains(expected), "{action:?}: {text}"),
                other => panic!("{action:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn actions_in_the_space_set_the_actuators_and_setpoints_stay_apart() {
        let roles = office_roles();
        let space = ActionSpace::new(ActionConfig::default(), &roles);
        let cases: [(ActionKind, &[f64], [f64; 5]); 4] = [
            // Level 24 of 66 from 15 °C is 21 °C, the pair 2 K apart.
            (ActionKind::Discrete, &[24.0, 32.0, 0.0, 0.0], [20.0, 22.0, 1.0, 1.0, 0.0]),
            (ActionKind::Continuous, &[21.0, 24.0, 0.5, 90.0, 0.25], [21.0, 24.0, 0.5, 90.0, 0.25]),
            // Heating above cooling, which EnergyPlus refuses: both to the midpoint, 0.1 K apart.
            (ActionKind::Continuous, &[30.0, 20.0, 1.0, 180.0, 0.0], [24.95, 25.05, 1.0, 180.0, 0.0]),
            (ActionKind::Continuous, &[22.0, 22.05, 1.0, 180.0, 0.0], [21.975, 22.075, 1.0, 180.0, 0.0]),
        ];
        for (kind, action, expected) in cases {
            let set = actuation(kind, &space, &roles, action).unwrap();
            let got: Vec<f64> = octopus_building::Actuator::ALL.iter().map(|&role| set.get(role).unwrap()).collect();
            for (got, expected) in got.iter().zip(expected) {
                assert!((got - expected).abs() < 1e-9, "{action:?}: {got:?} against {expected:?}");
            }
        }
    }
}
