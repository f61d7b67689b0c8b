//! `octopus replay TRACE`: a recorded session's EnergyPlus lines played to a
//! controller, with no EnergyPlus. The controller is the one `run` would
//! build from the same arguments (model, configuration, controller and the
//! rules beside it, period, weather), and it talks to the same session loop
//! over an in-memory pipe; every answer must equal the recorded one.
//!
//! A trace that carries its context (every one `--record` writes now) is
//! replayed as it was recorded with no flags; `--config` replaces the
//! recorded settings and each other flag overrides its part, and a mismatch
//! names the overrides, and any change of the calendar or the model, that
//! may explain it. Older traces replay with the flags they were run with.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use octopus_building::{BuildingController, HourlyTemperature};
use octopus_control::Controller;
use octopus_cosim::connection::Connection;
use octopus_cosim::session::run_session;
use octopus_cosim::trace::{read_trace, Direction};

use crate::cli::ReplayArgs;
use crate::run::{resolve_over, Resolved};
use octopus_env::config::{self, session_options, Model, Period};
use octopus_env::report::{self, RunInfo};
use octopus_env::simulation::{building_setup, policy, run_period, warm_up_at_fixed_values, weather_file};
use octopus_env::trace_context::{model_hash, TraceContext};

pub async fn command(args: ReplayArgs) -> Result<()> {
    let trace = read_trace(&args.trace)?;
    let context = TraceContext::read(&args.trace)?;
    let overridden = overrides(&args);
    let base = context.as_ref().map(TraceContext::config).unwrap_or_default();
    let Resolved { config, mut model, model_path, controller } = resolve_over(&args.common, base)?;
    if let Some(context) = &context {
        let overridden = match overridden.as_slice() {
            [] => String::new(),
            flags => format!("; overridden by {}", flags.join(", ")),
        };
        eprintln!("octopus replay: as recorded: {}{overridden}", context.summary());
    }
    // As `run` does it: a fixed controller's values are also the warm-up's,
    // so the first step is measured with them in effect.
    warm_up_at_fixed_values(&mut model, &controller)?;
    let idf =
        std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read the IDF {}", model.idf.display()))?;
    let period = run_period(&model, &idf, args.common.period.as_deref().or(config.period.as_deref()))?;
    let weather =
        args.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| model.default_weather.clone());
    config::check_weather(&weather)?;
    let (weather, _) = config::weather(&weather, &config::project_root());
    let forecast = HourlyTemperature(weather_file(&weather)?.dry_bulb());
    let changes = match &context {
        Some(context) => changes_from(context, &args, &overridden, &period, &model_path, &model)?,
        None => Vec::new(),
    };
    let (policy, label) = policy(&controller, &model, Some(&forecast))?;
    // `--fallback` as `run` takes it: a failing step answered by the rule
    // book, or (none) the end of the replay.
    let mut controller =
        config.with_fallback(BuildingController::new(building_setup(&model, &config, &period)?, policy));
    let spec = model.session_spec();
    controller.start(&spec.layout()).context("the controller does not fit the model")?;
    let options = session_options(config.timeouts.first_message_s, config.timeouts.read_s)?;

    let started = Instant::now();
    let (server_end, client_end) = tokio::io::duplex(1 << 16);
    let session = async {
        let mut connection = Connection::new(server_end, options.max_line);
        let outcome = run_session(&mut connection, &spec, &mut controller, &options, None).await;
        // The pipe closes with the server's end, so the player sees the end.
        drop(connection);
        outcome
    };
    let (outcome, played) = tokio::join!(session, octopus_cosim::replay::play(&trace, client_end));
    let took = started.elapsed();
    let exchanges = trace.iter().filter(|line| line.direction == Direction::FromEnergyPlus).count();
    match played {
        Ok(replayed) => {
            let summary = controller.summary();
            println!(
                "octopus replay: {} | {} | {label}: all {} answers equal the recording ({} lines from EnergyPlus), \
                 {:.1} kWh; replayed in {:.3} s",
                args.trace.display(),
                period.label(),
                replayed.replies,
                replayed.sent,
                summary.energy_kwh,
                took.as_secs_f64()
            );
            let session = match outcome {
                Ok(session) => session,
                Err(error) => bail!("the session failed after every recorded answer: {error}"),
            };
            if args.common.json {
                let period_label = period.label();
                let info = RunInfo {
                    model: &model.name,
                    weather: &weather.display().to_string(),
                    period: &period_label,
                    controller: &label,
                    mode: "replay",
                    energyplus: None,
                    dir: &args.trace,
                    timing: None,
                };
                println!("{}", report::summary_json(&info, &summary, &session));
            }
            Ok(())
        }
        Err(divergence) => {
            use octopus_cosim::replay::Divergence;
            let step = step_of(&trace, &divergence);
            let answer = match &divergence {
                Divergence::Reply { expected, got, .. } => {
                    format!("the controller answered\n  {got}\nwhere the recording has\n  {expected}")
                }
                Divergence::Closed { expected, .. } => {
                    // Why it ended, when the session knows (a controller
                    // that failed under `--fallback none`).
                    let why = match &outcome {
                        Err(error) => format!(" ({})", octopus_cosim::error_chain(error)),
                        Ok(_) => String::new(),
                    };
                    format!("the session ended{why} where the recording has\n  {expected}")
                }
            };
            let changes: String = changes.iter().map(|change| format!("\n{change}")).collect();
            bail!(
                "{} ({label}) differs from the recording {step}: {answer}{changes}\n(replayed {exchanges} recorded \
                 lines from EnergyPlus in {:.3} s)",
                args.trace.display(),
                took.as_secs_f64()
            )
        }
    }
}

/// The flags given that override part of a recording's context.
fn overrides(args: &ReplayArgs) -> Vec<&'static str> {
    let common = &args.common;
    [
        ("--config", common.config.is_some()),
        ("--model", common.model.is_some()),
        ("--period", common.period.is_some()),
        ("--weather", args.weather.is_some()),
        ("--controller", common.controller.is_some()),
        ("--checkpoint", common.checkpoint.is_some()),
        ("--set", !common.set.is_empty()),
        ("--window-lockout", common.window_lockout.is_some()),
        ("--window-lockout-margin", common.window_lockout_margin.is_some()),
        ("--window-contact", common.window_contact.is_some()),
        ("--window-lockout-season", common.window_lockout_season.is_some()),
        ("--heating-setback", common.heating_setback.is_some()),
        ("--daylight-dimming", common.daylight_dimming.is_some()),
        ("--fallback", common.exchange.fallback.is_some()),
    ]
    .into_iter()
    .filter_map(|(flag, given)| given.then_some(flag))
    .collect()
}

/// What differs from the recording's context, each a line for a mismatch
/// message: the overrides, the calendar, the model.
fn changes_from(
    context: &TraceContext,
    args: &ReplayArgs,
    overridden: &[&str],
    period: &Period,
    model_path: &Path,
    model: &Model,
) -> Result<Vec<String>> {
    let mut changes = Vec::new();
    if !overridden.is_empty() {
        changes.push(format!("overridden: {} (the recording ran {})", overridden.join(", "), context.summary()));
    }
    let recorded = config::parse_period(&context.period)?;
    if (recorded.begin, recorded.end) != (period.begin, period.end) {
        let by = if args.common.period.is_some() { "--period" } else { "--config" };
        changes.push(format!(
            "the calendar: the recording ran {} {}, and {by} replays {}",
            context.period,
            context.year,
            period.label()
        ));
    } else if context.year != config::CALENDAR_YEAR {
        changes.push(format!(
            "the calendar: the recording ran in {}'s, this build replays in {}'s",
            context.year,
            config::CALENDAR_YEAR
        ));
    }
    let hash = model_hash(model_path, model)?;
    if hash != context.model_sha256 {
        let by = match (args.common.model.is_some(), args.common.config.is_some()) {
            (true, _) => format!("--model {} is not the recorded model", model_path.display()),
            (false, true) => format!("--config's model {} is not the recorded model", model_path.display()),
            (false, false) => format!("the model {} changed since the recording", model_path.display()),
        };
        changes.push(format!("the model: {by} (SHA-256 {} against {})", short(&hash), short(&context.model_sha256)));
    }
    Ok(changes)
}

fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// "at exchange N (t = T s)" for the recorded EnergyPlus line the diverging
/// reply answers.
fn step_of(trace: &[octopus_cosim::trace::TraceLine], divergence: &octopus_cosim::replay::Divergence) -> String {
    use octopus_cosim::replay::Divergence;
    let index = match divergence {
        Divergence::Reply { index, .. } | Divergence::Closed { index, .. } => *index,
    };
    let mut asked = trace[..index].iter().filter(|line| line.direction == Direction::FromEnergyPlus);
    let exchange = asked.clone().count().saturating_sub(1);
    let time = asked
        .next_back()
        .and_then(|line| String::from_utf8_lossy(&line.bytes).split_whitespace().nth(5).map(str::to_owned))
        .and_then(|field| field.parse::<f64>().ok());
    match time {
        Some(time) => format!("at exchange {exchange} (t = {time} s, trace line {index})"),
        None => format!("at exchange {exchange} (trace line {index})"),
    }
}
