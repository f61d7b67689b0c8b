//! `octopus eval` and `octopus compare`: trained agents run greedily, alone
//! or beside the rule-based and setback baselines on the same weather and
//! period.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use octopus_building::{RuleBasedSetback, Summary};

use octopus::cli::{CompareArgs, EvalArgs, Scenario};
use octopus::run::{default_run_dir, finish};
use octopus_env::config::{load_config_and_model, ConfigFile, ControllerEntry, Model, HELD_OUT_SEEDS_FROM};
use octopus_env::report::{self, RunInfo};
use octopus_env::simulation::{simulate, Simulation};
use octopus_results::saving;

/// A scenario with its defaults filled in.
struct ScenarioChoice {
    config: ConfigFile,
    model: Model,
    weather: String,
    weather_variation: Option<(octopus_weather::Variation, u64)>,
    period: Option<String>,
}

fn scenario(scenario: &Scenario) -> Result<ScenarioChoice> {
    let (mut config, model) = load_config_and_model(scenario.config.as_deref(), scenario.model.as_deref())?;
    config.choose(scenario.exchange.choices(), octopus_env::config::TransportChoice::Auto);
    let weather =
        scenario.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| model.default_weather.clone());
    let period = scenario.period.clone().or_else(|| config.period.clone());
    let weather_variation = match scenario.weather_seed {
        None => None,
        Some(seed) => {
            if seed < HELD_OUT_SEEDS_FROM {
                tracing::warn!(
                    seed,
                    "weather seeds below {} are training seeds: an agent may have trained on this weather",
                    HELD_OUT_SEEDS_FROM
                );
            }
            let variation = config.training.weather_variation.variation()?.with_context(|| {
                "--weather-seed: [training.weather_variation] varies nothing (sigma, mu and solar_spread are 0)"
            })?;
            Some((variation, seed))
        }
    };
    Ok(ScenarioChoice { config, model, weather, weather_variation, period })
}

pub async fn eval_command(args: EvalArgs) -> Result<()> {
    let ScenarioChoice { config, model, weather, weather_variation, period } = scenario(&args.scenario)?;
    let model_name = model.name.clone();
    let outcome = simulate(
        Simulation {
            dir: args.scenario.out.clone().unwrap_or_else(|| default_run_dir(&format!("{model_name}-eval"))),
            config,
            model,
            weather,
            weather_variation,
            period,
            energyplus: None,
            record: None,
            connect_timeout_s: None,
            read_timeout_s: None,
        },
        ControllerEntry::Agent { checkpoint: args.checkpoint.clone(), rule_branches: args.rule_branches.clone() },
    )
    .await?;
    let period_label = outcome.period_label();
    let info = RunInfo::of(&outcome, &model_name, &period_label, "eval");
    finish(&info, &outcome.controller, &outcome.session, args.json)
}

pub async fn compare_command(args: CompareArgs) -> Result<()> {
    let ScenarioChoice { config, model, weather, weather_variation, period } = scenario(&args.scenario)?;
    let mut agents = Vec::new();
    if let Some(ddqn) = &args.ddqn {
        agents.push(("ddqn-hvac", ddqn.clone()));
    }
    if let Some(bdq) = &args.bdq {
        agents.push(("bdq", bdq.clone()));
    }
    let out = args.scenario.out.clone().unwrap_or_else(|| default_run_dir(&format!("{}-compare", model.name)));
    let compared = compare(&config, &model, &weather, weather_variation, period.as_deref(), &agents, &out).await?;
    let rows: Vec<(String, Summary)> = compared.iter().map(|c| (c.name.clone(), c.summary.clone())).collect();
    if args.json {
        println!("{}", comparison_json(&compared));
    } else {
        print!("{}", comparison_table(&rows));
        println!("runs in {}", out.display());
    }
    Ok(())
}

/// One controller's greedy run in a comparison.
pub struct Compared {
    pub name: String,
    pub summary: Summary,
    /// The same object as `octopus run --json` prints.
    pub json: serde_json::Value,
}

/// What `controller` saves of `baseline`'s energy; None when either is missing.
pub fn saved(compared: &[Compared], controller: &str, baseline: &str) -> Option<f64> {
    let energy = |name: &str| compared.iter().find(|c| c.name == name).map(|c| c.summary.energy_kwh);
    saving(energy(controller)?, energy(baseline)?)
}

/// `compare --json`: one object keyed by controller, plus BDQ's savings.
pub fn comparison_json(compared: &[Compared]) -> serde_json::Value {
    let mut object = serde_json::Map::new();
    for c in compared {
        object.insert(c.name.clone(), c.json.clone());
    }
    for baseline in ["rule-based", "setback", "ddqn-hvac"] {
        if let Some(fraction) = saved(compared, "bdq", baseline) {
            object.insert(format!("saved_vs_{}", baseline.replace('-', "_")), fraction.into());
        }
    }
    serde_json::Value::Object(object)
}

/// One greedy evaluation run of each controller on the same weather and
/// period, for `octopus compare`.
pub async fn compare(
    config: &ConfigFile,
    model: &Model,
    weather: &str,
    weather_variation: Option<(octopus_weather::Variation, u64)>,
    period: Option<&str>,
    agents: &[(&str, PathBuf)],
    out: &Path,
) -> Result<Vec<Compared>> {
    let mut controllers = vec![("rule-based".to_owned(), ControllerEntry::RuleBased)];
    if RuleBasedSetback::fits(&model.roles) {
        controllers.push(("setback".to_owned(), ControllerEntry::rule_based_setback()));
    }
    for (name, checkpoint) in agents {
        controllers.push(((*name).to_owned(), ControllerEntry::agent(checkpoint.clone())));
    }
    let mut rows = Vec::new();
    for (name, controller) in controllers {
        let outcome = simulate(
            Simulation {
                config: config.clone(),
                model: model.clone(),
                weather: weather.to_owned(),
                weather_variation,
                period: period.map(str::to_owned),
                dir: out.join(&name),
                energyplus: None,
                record: None,
                connect_timeout_s: None,
                read_timeout_s: None,
            },
            controller,
        )
        .await?;
        let summary = outcome.controller.summary();
        let period = outcome.period_label();
        let info = RunInfo::of(&outcome, &model.name, &period, "compare");
        let roles = &outcome.controller.setup().roles;
        report::write(&outcome.dir, &info, &summary, &outcome.session, roles, outcome.controller.records())?;
        let json = report::summary_json(&info, &summary, &outcome.session);
        rows.push(Compared { name, summary, json });
    }
    Ok(rows)
}

/// The comparison table, with energy saved against each baseline.
pub fn comparison_table(rows: &[(String, Summary)]) -> String {
    let mut text = format!(
        "{:<12} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9}\n",
        "controller", "energy kWh", "HVAC kWh", "lights kWh", "PMV viol", "lux viol", "CO2 viol"
    );
    for (name, s) in rows {
        text.push_str(&format!(
            "{name:<12} {:>10.1} {:>10.1} {:>10.1} {:>8.1}% {:>8.1}% {:>8.1}%\n",
            s.energy_kwh,
            s.hvac_kwh,
            s.lights_kwh,
            100.0 * s.pmv.violation_rate,
            100.0 * s.illuminance.violation_rate,
            100.0 * s.co2.violation_rate
        ));
    }
    // BOPTEST's core KPIs, so that the table can be set beside theirs.
    text.push_str(&format!(
        "{:<12} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}\n",
        "BOPTEST", "tdis K h", "idis ppm h", "ener /m2", "cost /m2", "emis /m2", "pele /m2", "time_rat"
    ));
    for (name, s) in rows {
        if let Some(k) = &s.kpis {
            text.push_str(&format!(
                "{name:<12} {:>10.2} {:>10.0} {:>10.3} {:>9.3} {:>9.3} {:>9.4} {:>9.1e}\n",
                k.tdis_kh, k.idis_ppmh, k.ener_kwh_m2, k.cost_per_m2, k.emis_kg_m2, k.pele_kw_m2, k.time_rat
            ));
        }
    }
    for (name, s) in rows.iter().skip(1) {
        for (baseline, b) in rows.iter().filter(|(other, _)| other != name) {
            if let Some(fraction) = saving(s.energy_kwh, b.energy_kwh) {
                text.push_str(&format!("{name} saves {:.1} % energy vs {baseline}\n", 100.0 * fraction));
            }
        }
    }
    text
}
