//! `octopus train`: an agent against EnergyPlus, episode after episode, with
//! per-episode weather, a CSV row per episode, atomic checkpoints, resume,
//! and an episode retried once when its EnergyPlus fails.

use std::fs::OpenOptions;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, ensure, Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use octopus_bdq::checkpoint::{self, CheckpointState};
use octopus_bdq::policy::shapes;
use octopus_bdq::{Agent, AgentPolicy, Exploration};
use octopus_building::{BuildingController, Policy, Rules, Summary};

use octopus::cli::TrainArgs;
use octopus_env::config::{load_config_and_model, state_items, ConfigFile, Model, TrainingEntry, HELD_OUT_SEEDS_FROM};
use octopus_env::simulation::{execute, prepare, Simulation};

use crate::events::EventWriter;
use crate::{action_config, hyperparameters, Kind};

pub async fn command(args: TrainArgs) -> Result<()> {
    let (mut config, model) = load_config_and_model(args.config.as_deref(), args.model.as_deref())?;
    config.choose(args.exchange.choices(), octopus_env::config::TransportChoice::Auto);
    if let Some(seed) = args.seed {
        config.agent.get_or_insert_with(Default::default).insert("seed".into(), toml::Value::Integer(seed.into()));
    }
    if let Some(path) = &args.config {
        // Here, so that the error names the file, as load_config's do.
        hyperparameters(&config).with_context(|| format!("invalid config {}", path.display()))?;
    }
    let (out, resume) = match (&args.out, &args.resume) {
        (Some(out), None) => (out.clone(), false),
        (None, Some(dir)) => (dir.clone(), true),
        _ => bail!("give --out DIR for a new run or --resume DIR to continue one"),
    };
    let kind = Kind::parse(&args.agent)?;
    let started = std::time::Instant::now();
    let trained = train(TrainRequest {
        kind,
        config,
        model,
        episodes: args.episodes,
        out: out.clone(),
        resume,
        progress: !args.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
    })
    .await?;
    let fallback = match trained.fallback_steps {
        0 => String::new(),
        steps => format!(", {steps} answered by the rule book (the agent failed; episodes.csv's fallback_steps)"),
    };
    println!(
        "octopus train: {} episodes of {} ({} steps{fallback}, {} learner steps) in {:.1} s; checkpoint in {}, \
         episodes in {}",
        trained.episodes,
        kind.name(),
        trained.env_steps,
        trained.learn_steps,
        started.elapsed().as_secs_f64(),
        out.join("checkpoint").display(),
        out.join("episodes.csv").display()
    );
    Ok(())
}

/// What `octopus train` is asked to do.
pub struct TrainRequest {
    pub kind: Kind,
    pub config: ConfigFile,
    pub model: Model,
    pub episodes: u64,
    /// The run's folder: episodes.csv, checkpoint/, episodes/NNNN/.
    pub out: PathBuf,
    /// Continue the run in `out` from its checkpoint.
    pub resume: bool,
    pub progress: bool,
}

/// What a training run did.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    pub episodes: u64,
    pub env_steps: u64,
    pub learn_steps: u64,
    /// The steps of this call's episodes that the rule book answered
    /// because the agent failed (the run's `fallback`).
    pub fallback_steps: u64,
}

const EPISODE_HEADER: &str = "episode,weather,weather_seed,period,steps,total_reward,energy_kwh,hvac_kwh,lights_kwh,pmv_violation_rate,illuminance_violation_rate,co2_violation_rate,wall_s,learner_s,energyplus_s,mean_loss,fallback_steps";

/// What a configuration is checked for before a run writes anything (a bad
/// `[agent]`, rule, state layout, action space or weather variation leaves
/// no run folder), and what the checks give the run.
pub struct Checked {
    pub hp: octopus_bdq::Hyperparameters,
    pub branches: Vec<String>,
    pub encoder: octopus_building::StateEncoder,
    pub space: octopus_building::ActionSpace,
    pub state_names: Vec<String>,
    pub variation: Option<octopus_weather::Variation>,
}

/// `train`'s checks of `config` for a `kind` agent on `model` over `episodes`.
pub fn check_configuration(kind: Kind, config: &ConfigFile, model: &Model, episodes: u64) -> Result<Checked> {
    let training = &config.training;
    // Before anything is written: a bad [agent] leaves no run folder.
    let hp = hyperparameters(config)?;
    ensure!(!training.weathers.is_empty() && !training.periods.is_empty(), "[training] needs weathers and periods");
    let branches = kind.branches(training);
    let items = state_items(&training.state)?;
    let (encoder, space) = shapes(
        &model.roles,
        action_config(&branches, training.levels, training.window_range)?,
        &items,
        training.history,
    )
    .with_context(|| format!("[training] state does not fit {}", model.name))?;
    let state_names: Vec<String> = encoder.items().iter().map(|item| item.name().to_owned()).collect();
    let variation = training.weather_variation.variation()?;
    ensure!(
        variation.is_none() || episodes <= HELD_OUT_SEEDS_FROM,
        "{episodes} episodes would reach the held-out weather seeds (from {HELD_OUT_SEEDS_FROM})"
    );
    ensure!(
        !training.warm_start_frozen || training.warm_start.is_some(),
        "[training] warm_start_frozen needs warm_start: the agent to start from"
    );
    Ok(Checked { hp, branches, encoder, space, state_names, variation })
}

pub async fn train(request: TrainRequest) -> Result<Trained> {
    let TrainRequest { kind, config, model, episodes, out, resume, progress } = request;
    let training = config.training.clone();
    let Checked { hp, branches, encoder, space, state_names, variation } =
        check_configuration(kind, &config, &model, episodes)?;
    let checkpoint_dir = out.join("checkpoint");
    let csv_path = out.join("episodes.csv");
    let mut warm_started_from = None;
    let (agent, mut done) = if resume {
        let (agent, state) = checkpoint::load(&checkpoint_dir)
            .with_context(|| format!("--resume: no checkpoint to continue in {}", checkpoint_dir.display()))?;
        ensure!(
            state.kind == kind.name(),
            "the checkpoint in {} is a {} agent, not {}",
            out.display(),
            state.kind,
            kind.name()
        );
        ensure!(
            state.state_items == state_names
                && state.history == training.history
                && state.branches == branches
                && state.levels == training.levels
                && state.window_range == training.window_range,
            "the checkpoint in {} has state [{}] with history {}, branches {:?}, levels {:?} and window range {:?}; \
             the configuration asks for [{}] with history {}, branches {:?}, levels {:?} and window range {:?}",
            out.display(),
            state.state_items.join(", "),
            state.history,
            state.branches,
            state.levels,
            state.window_range,
            state_names.join(", "),
            training.history,
            branches,
            training.levels,
            training.window_range
        );
        // The rules around the agent's choices: a resume under others would
        // teach the same network from other consequences.
        if let Some((name, trained, asked)) = state.rules.differences(&training.rules).into_iter().next() {
            bail!(
                "the checkpoint in {} was trained with {name} = {trained}; the configuration asks for {asked}",
                out.display()
            );
        }
        tracing::info!(episodes = state.episodes, env_steps = state.env_steps, "resuming");
        warm_started_from = state.warm_started_from.clone();
        (agent, state.episodes)
    } else {
        ensure!(
            !checkpoint_dir.exists(),
            "{} already holds a training run; use --resume to continue it",
            out.display()
        );
        std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
        let mut agent = Agent::new(encoder.len(), &space.sizes(), hp.exploration.unwrap_or(kind.exploration()), hp)?;
        if let Some(from) = &training.warm_start {
            warm_started_from = Some(warm_start(&mut agent, from, &state_names, &branches, &training)?);
        }
        (agent, 0)
    };
    truncate_csv_to(&csv_path, done)?;
    let mut events =
        EventWriter::create(&out, done).with_context(|| format!("cannot write an event file in {}", out.display()))?;
    tracing::info!(agent = kind.name(), hyperparameters = ?agent.hp, state = encoder.len(), branches = ?space.sizes(), "agent");
    eprintln!("octopus train: {} with {:?}", kind.name(), agent.hp);
    // The window's range is said only for a building that has a window.
    let window = if model.roles.has(octopus_building::Actuator::WindowOpening) {
        format!(", window opening {}–{}", training.window_range[0], training.window_range[1])
    } else {
        String::new()
    };
    eprintln!(
        "octopus train: state [{}] × {} steps = {} values, branches {:?} ({} joint actions){window}{}",
        state_names.join(", "),
        training.history + 1,
        encoder.len(),
        space.sizes(),
        space.joint_size(),
        if training.rules.lights_shutoff() { ", lights off outside office hours" } else { "" }
    );
    if let Some(lockout) = training.rules.window() {
        eprintln!("octopus train: {lockout}");
    }
    if let Some(setback) = training.rules.heating_setback() {
        eprintln!("octopus train: {setback}, whatever the agent asks");
    }
    if let Some(lux) = training.rules.daylight_floor_lux() {
        eprintln!("octopus train: within office hours the lights dim no lower than what keeps {lux} lux at the desk");
    }

    let bars = MultiProgress::new();
    if !progress {
        bars.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let overall = bars.add(ProgressBar::new(episodes));
    overall.set_style(ProgressStyle::with_template("episodes {bar:30} {pos}/{len} {msg}").expect("a valid template"));
    overall.set_position(done);

    let seed = agent.hp.seed;
    let mut policy = AgentPolicy::new(agent, encoder, space, true, seed ^ done);
    policy.set_rules(training.rules.agent_rules(model.design_illuminance_lux));
    policy.set_learner_beside(training.learner_sync_steps);
    // The exchange keeps to one CPU where that pays; the learner, spawned
    // from it, would inherit that CPU and compete with EnergyPlus there.
    let pinning = octopus_env::simulation::pinning(config.energyplus.pin.unwrap_or_default());
    if pinning.cpu.is_some() && !pinning.others.is_empty() {
        let others = pinning.others.clone();
        policy.set_learner_placement(std::sync::Arc::new(move || {
            if let Err(error) = octopus_cosim::affinity::pin_current_thread_to(&others) {
                tracing::warn!(%error, "cannot keep the learner off the exchange's CPU");
            }
        }));
    }
    if training.learner_sync_steps > 0 && std::env::var_os("OMP_NUM_THREADS").is_none() {
        // libtorch's default of one thread per core has its second thread
        // fight EnergyPlus and the actor for the other core: measured on
        // two cores, 6.76 s per January episode against 4.58 s with one.
        octopus_bdq::set_libtorch_threads(1);
        tracing::info!("one libtorch thread, beside EnergyPlus (set OMP_NUM_THREADS to choose)");
    }
    let mut fallback_steps = 0;
    while done < episodes {
        let weather = training.weathers[(done % training.weathers.len() as u64) as usize].clone();
        let period = training.periods[(done % training.periods.len() as u64) as usize].clone();
        // Seeds below HELD_OUT_SEEDS_FROM: the episode number is the seed.
        let weather_seed = variation.map(|_| done);
        let dir = out.join("episodes").join(format!("{done:04}"));
        // An episode whose EnergyPlus dies or fails is retried once on a
        // fresh folder. The transitions it stored stay in the replay buffer:
        // each is whole (stored only once its next state arrived), and the
        // step counter counts them. Its statistics are dropped with it.
        let mut attempt = 1;
        let (prepared, summary, report, started) = loop {
            remove_leftover(&dir)?;
            let prepared = prepare(
                Simulation {
                    config: ConfigFile { controller: None, ..config.clone() },
                    model: model.clone(),
                    weather: weather.clone(),
                    weather_variation: variation.map(|v| (v, done)),
                    period: Some(period.clone()),
                    dir: dir.clone(),
                    energyplus: None,
                    record: None,
                    connect_timeout_s: None,
                    read_timeout_s: None,
                },
                None,
            )
            .await?;
            let steps_bar = bars.add(ProgressBar::new(prepared.period.steps()));
            steps_bar.set_style(
                ProgressStyle::with_template("  episode {prefix} {bar:30} {pos}/{len} steps")
                    .expect("a valid template"),
            );
            steps_bar.set_prefix(done.to_string());
            let bar = steps_bar.clone();
            policy.on_step(move |steps| bar.set_position(steps));
            policy.set_training(true, seed ^ done.wrapping_mul(0x9E37_79B9));
            policy.set_forecast(Some(prepared.forecast.clone()));
            let started = Instant::now();
            let mut controller = prepared.config.with_fallback(BuildingController::new(prepared.setup()?, policy));
            let result = execute(&prepared, &mut controller, octopus_env::simulation::Company::Shared).await;
            let summary = controller.summary();
            policy = controller.into_policy();
            policy.end_of_episode();
            steps_bar.finish_and_clear();
            if weather_seed.is_some() {
                let _ = std::fs::remove_file(&prepared.weather);
            }
            match result {
                Ok(report) => break (prepared, summary, report, started),
                // The agent's own failure (with `fallback = "none"`) comes
                // again on a fresh folder: only EnergyPlus's is retried.
                Err(error) if attempt == 1 && !octopus_env::simulation::the_controller_failed(&error) => {
                    let _ = policy.take_stats();
                    bars.suspend(|| {
                        tracing::warn!("episode {done} failed; retrying it once on a fresh folder: {error:#}");
                        eprintln!("octopus train: episode {done} failed, retrying it once: {error:#}");
                    });
                    attempt += 1;
                }
                Err(error) => {
                    return Err(error.context(format!(
                        "episode {done} failed twice; the last checkpoint stays in {}",
                        checkpoint_dir.display()
                    )))
                }
            }
        };
        if !training.keep_episode_output {
            remove_leftover(&dir)?;
        }
        let stats = policy.take_stats();
        let wall = started.elapsed().as_secs_f64();
        let learner = stats.learner_time.as_secs_f64();
        // EnergyPlus's share is what the session took besides waiting for
        // the learner; beside it, the learner's own time overlaps EnergyPlus.
        let waited = stats.learner_wait.as_secs_f64();
        let row = episode_row(
            done,
            &prepared.weather_label,
            weather_seed,
            &prepared.period.name,
            &summary,
            stats.total_reward,
            wall,
            learner,
            report.summary.wall.as_secs_f64() - waited,
            stats.mean_loss,
        );
        append_csv(&csv_path, &row)?;
        let exploration = match policy.agent().exploration {
            Exploration::Gaussian => ("train/sigma", policy.agent().sigma()),
            Exploration::EpsilonGreedy => ("train/epsilon", policy.agent().epsilon()),
        };
        let kpis = summary.kpis.expect("a building controller's summary has its KPIs");
        events
            .scalars(
                done,
                &[
                    ("episode/reward", stats.total_reward),
                    ("episode/energy_kwh", summary.energy_kwh),
                    ("episode/pmv_violation", summary.pmv.violation_rate),
                    ("episode/illuminance_violation", summary.illuminance.violation_rate),
                    ("episode/co2_violation", summary.co2.violation_rate),
                    ("kpi/tdis_kh", kpis.tdis_kh),
                    ("kpi/idis_ppmh", kpis.idis_ppmh),
                    ("kpi/ener_kwh_m2", kpis.ener_kwh_m2),
                    ("kpi/cost_per_m2", kpis.cost_per_m2),
                    ("kpi/emis_kg_m2", kpis.emis_kg_m2),
                    ("kpi/pele_kw_m2", kpis.pele_kw_m2),
                    ("kpi/time_rat", kpis.time_rat),
                    // No loss before the learner's first update (episodes.csv says 0).
                    ("train/loss", if stats.learn_steps > 0 { stats.mean_loss } else { f64::NAN }),
                    exploration,
                    ("time/wall_s", wall),
                    ("time/learner_s", learner),
                    ("time/energyplus_s", report.summary.wall.as_secs_f64() - waited),
                ],
            )
            .with_context(|| format!("cannot write {}", events.path().display()))?;
        fallback_steps += summary.fallback_steps;
        done += 1;
        overall.set_position(done);
        overall.set_message(format!(
            "reward {:.1}, {:.0} kWh, PMV violation {:.0} %",
            stats.total_reward,
            summary.energy_kwh,
            100.0 * summary.pmv.violation_rate
        ));
        if done % training.checkpoint_every.max(1) == 0 || done == episodes {
            let layout = Layout {
                kind,
                branches: &branches,
                levels: training.levels,
                window_range: training.window_range,
                history: training.history,
                state_items: &state_names,
                rules: &training.rules,
                warm_started_from: warm_started_from.as_deref(),
            };
            save_checkpoint(&checkpoint_dir, policy.agent_mut(), &layout, done, training.save_replay)?;
            if training.keep_checkpoints {
                let snapshot = out.join("snapshots").join(format!("episode-{done:04}"));
                save_checkpoint(&snapshot, policy.agent_mut(), &layout, done, false)?;
            }
        }
    }
    overall.finish();
    Ok(Trained {
        episodes: done,
        env_steps: policy.agent().env_steps,
        learn_steps: policy.agent().learn_steps,
        fallback_steps,
    })
}

/// Starts `agent` from the trained agent in `from` (`[training]
/// warm_start`) after checking that its state, network sizes and branches
/// agree with this run's; returns the provenance the checkpoint records.
fn warm_start(
    agent: &mut Agent,
    from: &Path,
    state_names: &[String],
    branches: &[String],
    training: &TrainingEntry,
) -> Result<String> {
    let source = checkpoint::read_state(from)
        .with_context(|| format!("[training] warm_start: no trained agent in {}", from.display()))?;
    let hp = &agent.hp;
    let shared_branches = source.branches.len().min(branches.len());
    ensure!(
        source.state_items == state_names
            && source.history == training.history
            && source.hyperparameters.trunk == hp.trunk
            && source.hyperparameters.branch_hidden == hp.branch_hidden
            && source.branches[..shared_branches] == branches[..shared_branches]
            && source.branch_sizes[..shared_branches]
                == agent.branch_sizes[..shared_branches].iter().map(|&n| n as usize).collect::<Vec<_>>(),
        "[training] warm_start: the agent in {} has state [{}] with history {}, trunk {:?}, branch width {} and \
         branches {:?} of {:?} levels; this run has [{}] with history {}, trunk {:?}, branch width {} and branches \
         {:?} of {:?}",
        from.display(),
        source.state_items.join(", "),
        source.history,
        source.hyperparameters.trunk,
        source.hyperparameters.branch_hidden,
        source.branches,
        source.branch_sizes,
        state_names.join(", "),
        training.history,
        hp.trunk,
        hp.branch_hidden,
        branches,
        agent.branch_sizes
    );
    ensure!(
        !source.branches[..shared_branches].iter().any(|b| b == "window")
            || source.window_range == training.window_range,
        "[training] warm_start: the agent in {} opens the window over {:?}; this run over {:?}",
        from.display(),
        source.window_range,
        training.window_range
    );
    let untouched = checkpoint::warm_start(agent, from)
        .with_context(|| format!("[training] warm_start: cannot copy the weights in {}", from.display()))?;
    let provenance = format!("{} of {} episodes in {}", source.kind, source.episodes, from.display());
    eprintln!("octopus train: starting from the {provenance}; initial weights kept: {}", untouched.join(", "));
    if training.warm_start_frozen {
        // The value head learns on: the greedy action of a copied branch
        // depends on the trunk and its advantages alone, while the level of
        // every Q must follow the rewards of the subsystems added (frozen,
        // it left the TD errors as large as in the first episode).
        let copied: Vec<String> = agent
            .online_store()
            .variables()
            .into_keys()
            .filter(|name| !untouched.contains(name) && !name.starts_with("value_"))
            .collect();
        agent.freeze(&copied)?;
        eprintln!("octopus train: the copied weights stay fixed: {}", agent.frozen().join(", "));
    }
    Ok(provenance)
}

/// What a checkpoint records of the agent's shape, besides its weights.
struct Layout<'a> {
    kind: Kind,
    branches: &'a [String],
    levels: [usize; 4],
    window_range: [f64; 2],
    history: usize,
    state_items: &'a [String],
    rules: &'a Rules,
    warm_started_from: Option<&'a str>,
}

fn save_checkpoint(dir: &Path, agent: &mut Agent, layout: &Layout<'_>, episodes: u64, with_replay: bool) -> Result<()> {
    let Layout { kind, branches, levels, window_range, history, state_items, rules, warm_started_from } = *layout;
    let state = CheckpointState {
        kind: kind.name().into(),
        hyperparameters: agent.hp.clone(),
        exploration: agent.exploration,
        state_size: agent.state_size as usize,
        branch_sizes: agent.branch_sizes.iter().map(|&n| n as usize).collect(),
        branches: branches.to_vec(),
        levels,
        window_range,
        history,
        state_items: state_items.to_vec(),
        rules: rules.clone(),
        env_steps: agent.env_steps,
        learn_steps: agent.learn_steps,
        episodes,
        optimizer_steps: agent.optimizer_steps(),
        warm_started_from: warm_started_from.map(str::to_owned),
        frozen: agent.frozen().to_vec(),
    };
    checkpoint::save(dir, agent, &state, with_replay)
        .with_context(|| format!("cannot write the checkpoint {}", dir.display()))
}

#[allow(clippy::too_many_arguments)]
fn episode_row(
    episode: u64,
    weather: &str,
    weather_seed: Option<u64>,
    period: &str,
    summary: &Summary,
    total_reward: f64,
    wall: f64,
    learner: f64,
    energyplus: f64,
    mean_loss: f64,
) -> String {
    let quoted = |text: &str| format!("\"{}\"", text.replace('"', "\"\""));
    format!(
        "{episode},{},{},{},{},{total_reward},{},{},{},{},{},{},{wall},{learner},{energyplus},{mean_loss},{}",
        quoted(weather),
        weather_seed.map(|s| s.to_string()).unwrap_or_default(),
        quoted(period),
        summary.steps,
        summary.energy_kwh,
        summary.hvac_kwh,
        summary.lights_kwh,
        summary.pmv.violation_rate,
        summary.illuminance.violation_rate,
        summary.co2.violation_rate,
        summary.fallback_steps,
    )
}

fn append_csv(path: &Path, row: &str) -> Result<()> {
    let new = !path.exists();
    let mut file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    if new {
        writeln!(file, "{EPISODE_HEADER}")?;
    }
    writeln!(file, "{row}")?;
    file.sync_data()?;
    Ok(())
}

/// Removes an episode folder left by an interrupted or failed attempt (or a
/// finished episode whose output is not kept): it is ours, under the run's
/// episodes/, and EnergyPlus needs an empty one.
fn remove_leftover(dir: &Path) -> Result<()> {
    match std::fs::remove_dir_all(dir) {
        Ok(()) => Ok(()),
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(error) => Err(error).with_context(|| format!("cannot remove {}", dir.display())),
    }
}

/// A resumed run keeps the rows of the checkpointed episodes and drops those
/// of episodes after it, which the run repeats. A run begun by an older
/// build, whose header lacks the columns added since, gets today's header
/// and its rows those columns empty, so that every row has every column.
fn truncate_csv_to(path: &Path, episodes: u64) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(()) };
    let mut lines = text.lines();
    let header = lines.next().unwrap_or(EPISODE_HEADER);
    let missing = EPISODE_HEADER.strip_prefix(header).map_or(0, |added| added.matches(',').count());
    let header = if missing > 0 { EPISODE_HEADER } else { header };
    let rows = lines.take(episodes as usize).map(|row| format!("{row}{}", ",".repeat(missing)));
    let kept: Vec<String> = std::iter::once(header.to_owned()).chain(rows).collect();
    std::fs::write(path, kept.join("\n") + "\n").with_context(|| format!("cannot rewrite {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_runs_csv_keeps_its_checkpointed_rows_under_todays_header() {
        let older_header = EPISODE_HEADER.strip_suffix(",fallback_steps").expect("the last column added");
        let cases = [
            // (header written, rows, kept, rows expected after)
            (EPISODE_HEADER, vec!["0,a", "1,b", "2,c"], 2, vec!["0,a", "1,b"]),
            (older_header, vec!["0,a", "1,b"], 2, vec!["0,a,", "1,b,"]),
            (older_header, vec!["0,a", "1,b"], 0, vec![]),
        ];
        let dir = tempfile::tempdir().unwrap();
        for (header, rows, kept, expected) in cases {
            let path = dir.path().join("episodes.csv");
            std::fs::write(&path, format!("{header}\n{}\n", rows.join("\n"))).unwrap();
            truncate_csv_to(&path, kept).unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            let mut lines = text.lines();
            assert_eq!(lines.next(), Some(EPISODE_HEADER), "{header}");
            assert_eq!(lines.collect::<Vec<_>>(), expected, "{header}, {kept} kept");
        }
    }
}
