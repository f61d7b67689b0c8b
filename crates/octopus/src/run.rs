//! `octopus run`: spawn EnergyPlus, co-simulate to the end of the run
//! period, print and write the table row.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};
use octopus_building::{BuildingController, Policy, RuleBasedSetback};
use octopus_control::Setback;

use crate::cli::{Common, RunArgs};
use octopus_env::config::{self, load_config, load_model, ConfigFile, ControllerEntry, Model};
use octopus_env::report::{self, RunInfo};
use octopus_env::simulation::{simulate, Simulation};
use octopus_env::trace_context::TraceContext;

pub struct Resolved {
    pub config: ConfigFile,
    pub model: Model,
    /// The model description the model was loaded from.
    pub model_path: PathBuf,
    pub controller: ControllerEntry,
}

pub fn resolve(common: &Common) -> Result<Resolved> {
    resolve_over(common, ConfigFile::default())
}

/// [`resolve`] where `--config`, when given, replaces `base`, and the
/// other flags override either.
pub fn resolve_over(common: &Common, base: ConfigFile) -> Result<Resolved> {
    let mut config = match &common.config {
        Some(path) => load_config(path)?,
        None => base,
    };
    let model_path = match &common.model {
        Some(named) => config::resolve_model(named)?,
        None => config.model.clone().unwrap_or_else(|| config::project_root().join(config::DEFAULT_MODEL)),
    };
    let model = load_model(&model_path)?;
    if let Some(seconds) = common.first_message_timeout {
        config.timeouts.first_message_s = Some(seconds);
    }
    if common.energyplus_output {
        config.energyplus.keep_output = Some(true);
    }
    // `run` speaks the protocol this project exists for unless told otherwise.
    config.choose(common.exchange.choices(), octopus_env::config::TransportChoice::Bcvtb);
    let controller = match common.controller.as_deref() {
        Some("rule-based") => ControllerEntry::RuleBased,
        // A building with both setpoint roles gets the rule-based baseline
        // with a setback; one without roles (two setpoint inputs) the
        // wire-level setback.
        Some("setback") if RuleBasedSetback::fits(&model.roles) => ControllerEntry::rule_based_setback(),
        Some("setback") => {
            let Setback { occupied, unoccupied, occupied_hours: (start, end) } = Setback::office_default();
            ControllerEntry::Setback { occupied, unoccupied, occupied_hours: [start, end] }
        }
        Some("fixed") | None if !common.set.is_empty() => ControllerEntry::Fixed { values: parse_set(&common.set)? },
        Some("fixed") => bail!("--controller fixed needs --set ROLE=VALUE for the actuators to fix"),
        Some("bdq" | "ddqn-hvac" | "agent") => match &common.checkpoint {
            Some(checkpoint) => ControllerEntry::agent(checkpoint.clone()),
            None => bail!("--controller {} needs --checkpoint DIR", common.controller.as_deref().unwrap_or("")),
        },
        _ => config.controller.clone().unwrap_or(ControllerEntry::RuleBased),
    };
    // --set beside another controller holds those actuators under it.
    let controller = match controller {
        ControllerEntry::Fixed { .. } => controller,
        other if !common.set.is_empty() => {
            ControllerEntry::Holding { values: parse_set(&common.set)?, controller: Box::new(other) }
        }
        other => other,
    };
    // The rules in the order an agent's apply them (`AgentRules`): the
    // heating setback first, so that the window lockout's margin and
    // contact read the setpoint in effect, capped; the lockout and the
    // daylight dimming last, so that they close even a held window and dim
    // even held lights.
    let controller = match common.heating_setback {
        Some(cap_c) => ControllerEntry::HeatingSetback { cap_c, controller: Box::new(controller) },
        None => controller,
    };
    let controller = match common.window_lockout {
        Some(min_outdoor_c) => ControllerEntry::WindowLockout {
            min_outdoor_c,
            heating_margin_k: common.window_lockout_margin,
            contact_heating_c: common.window_contact,
            prevailing_min_c: common.window_lockout_season,
            controller: Box::new(controller),
        },
        None => controller,
    };
    let controller = match common.daylight_dimming {
        Some(target_lux) => ControllerEntry::DaylightDimming { target_lux, controller: Box::new(controller) },
        None => controller,
    };
    Ok(Resolved { config, model, model_path, controller })
}

fn parse_set(pairs: &[String]) -> Result<BTreeMap<String, f64>> {
    pairs
        .iter()
        .map(|pair| {
            let (role, value) = pair.split_once('=').with_context(|| format!("--set {pair:?}: expected ROLE=VALUE"))?;
            let value: f64 =
                value.trim().parse().with_context(|| format!("--set {pair:?}: {value:?} is not a number"))?;
            Ok((role.trim().to_owned(), value))
        })
        .collect()
}

pub async fn command(args: RunArgs) -> Result<()> {
    let Resolved { config, model, model_path, controller } = resolve(&args.common)?;
    let weather =
        args.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| model.default_weather.clone());
    let period = args.common.period.clone().or_else(|| config.period.clone());
    let model_name = model.name.clone();
    let record = recording(&args.common, &model_path, &model, &weather, period.as_deref(), &controller, &config)?;
    let outcome = simulate(
        Simulation {
            dir: args.out.clone().unwrap_or_else(|| default_run_dir(&model.name)),
            config,
            model,
            weather,
            weather_variation: None,
            period,
            energyplus: args.common.energyplus.clone(),
            record,
            connect_timeout_s: args.common.connect_timeout,
            read_timeout_s: args.common.read_timeout,
        },
        controller,
    )
    .await?;
    let period_label = outcome.period_label();
    let info = RunInfo::of(&outcome, &model_name, &period_label, "run");
    finish(&info, &outcome.controller, &outcome.session, args.common.json)
}

/// The trace `--record` asks for, with the context that replays it.
pub(crate) fn recording(
    common: &Common,
    model_path: &std::path::Path,
    model: &Model,
    weather: &str,
    period: Option<&str>,
    controller: &ControllerEntry,
    config: &ConfigFile,
) -> Result<Option<octopus_cosim::trace::Recording>> {
    let Some(path) = &common.record else { return Ok(None) };
    let idf =
        std::fs::read_to_string(&model.idf).with_context(|| format!("cannot read the IDF {}", model.idf.display()))?;
    let period = octopus_env::simulation::run_period(model, &idf, period)?;
    let context = TraceContext::of(model_path, model, weather, &period, controller, config)?;
    Ok(Some(octopus_cosim::trace::Recording {
        path: path.clone(),
        timestamps: common.record_timestamps,
        context: Some(context.to_line()),
    }))
}

pub fn finish<P: Policy>(
    info: &RunInfo<'_>,
    controller: &BuildingController<P>,
    session: &octopus_cosim::SessionSummary,
    json: bool,
) -> Result<()> {
    let summary = controller.summary();
    report::write(info.dir, info, &summary, session, &controller.setup().roles, controller.records())?;
    if json {
        println!("{}", report::summary_json(info, &summary, session));
    } else {
        print!("{}", report::table(info, &summary, session));
    }
    Ok(())
}

pub fn default_run_dir(model: &str) -> PathBuf {
    let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
    PathBuf::from("runs").join(format!("{model}-{}-{}", now.as_secs(), std::process::id()))
}

#[cfg(test)]
mod tests {
    use clap::Parser;
    use octopus_building::{Context, Observation, Sensor};

    use super::*;
    use crate::cli::Command;
    use crate::Cli;

    fn resolved(args: &[&str]) -> Resolved {
        let cli = Cli::try_parse_from(["octopus", "run"].iter().chain(args)).unwrap();
        let Command::Run(args) = cli.command else { unreachable!("a run") };
        resolve(&args.common).unwrap()
    }

    /// Guards the order: the CLI's rules nested as an agent's apply them.
    #[test]
    fn the_rules_nest_as_an_agent_applies_them_the_setback_inside_the_lockout() {
        let resolved = resolved(&[
            "--controller=rule-based",
            "--set=window_opening=1",
            "--heating-setback=16",
            "--window-lockout=10",
            "--window-lockout-margin=1",
            "--daylight-dimming=500",
        ]);
        let kinds: Vec<&str> = resolved
            .controller
            .layers()
            .map(|layer| match layer {
                ControllerEntry::DaylightDimming { .. } => "daylight dimming",
                ControllerEntry::WindowLockout { .. } => "window lockout",
                ControllerEntry::HeatingSetback { .. } => "heating setback",
                ControllerEntry::Holding { .. } => "holding",
                ControllerEntry::RuleBased => "rule-based",
                ControllerEntry::Fixed { .. } => "fixed",
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(kinds, ["daylight dimming", "window lockout", "heating setback", "holding", "rule-based"]);
    }

    /// Guards the divergence from `AgentRules`: the lockout's margin read
    /// the uncapped setpoint when the setback wrapped the lockout.
    #[test]
    fn the_window_lockout_reads_the_capped_heating_setpoint() {
        let Resolved { model, controller, .. } = resolved(&[
            "--set=heating_setpoint=21",
            "--set=window_opening=1",
            "--heating-setback=16",
            "--window-lockout=10",
            "--window-lockout-margin=1",
        ]);
        let (mut policy, _) = octopus_env::simulation::policy(&controller, &model, None).unwrap();
        // A Saturday night: the cap holds heating at 16 °C; the room at 18 °C
        // is more than 1 K above that (not above 21 + 1), and 12 °C outdoors
        // is above the lockout and cooler than the room.
        let roles = &model.roles;
        let mut outputs = vec![0.0; roles.sensors.len()];
        outputs[roles.sensor_index(Sensor::OutdoorTemperature).unwrap()] = 12.0;
        outputs[roles.sensor_index(Sensor::IndoorTemperature).unwrap()] = 18.0;
        let clock = chrono::NaiveDate::from_ymd_opt(2017, 1, 14).unwrap().and_hms_opt(2, 0, 0).unwrap();
        let context = Context {
            time: 900.0,
            clock,
            observation: Observation::new(roles, &outputs),
            reward: None,
            measures: None,
        };
        let actuation = policy.act(&context).unwrap();
        assert_eq!(actuation.heating_setpoint, Some(16.0), "capped at night");
        assert_eq!(actuation.window_opening, Some(1.0), "open: the room is above the capped setpoint plus the margin");
    }
}
