//! The study's report (`octopus report`): the results README and its
//! figures, from the committed data folder (`results/data`) and a hand-written template, beside the
//! OCTOPUS paper's numbers. It runs nothing: every figure is read back from
//! the data, so the README can be checked against what is committed.
//!
//! The data folder (`scripts/experiments.sh report` exports it from the run
//! folders):
//! - `training/RUN.csv`: a training run's `episodes.csv`; the main runs are
//!   `CITY-AGENT` (seed 0) and `CITY-AGENT-seedN`;
//! - `selection/CITY-AGENT-ranking.csv`: how `select` ranked the main
//!   agents' candidates;
//! - `comparisons/NAME/CONTROLLER.json`: a comparison's run summaries, and
//!   for the main cases `daily.csv` (controller, day, energy_kwh). `NAME`
//!   sorts it: `main-CITY-PERIOD` is the main table, `heldout-…` its twin on
//!   weather no agent trained on, `ablation-LABEL`, `rho-LABEL` and
//!   `settings-LABEL` the sweeps' tables;
//! - `seeds.csv`: every seed's last agent on the main cases;
//! - `budget.csv` and `branches.csv` (optional): the January question's
//!   budget curve and branch swap ([`january`]).
//!
//! The template is Markdown with `{{block}}` placeholders ([`BLOCKS`]), each
//! replaced by a generated table or line; everything else is the
//! experimenter's prose.
//!
//! Beside it: [`stats`], the seeds' intervals (rliable's stratified
//! bootstrap), and [`select`], the pre-registered rule that picks the agent
//! to ship (`octopus select`).

pub mod daily;
mod error;
mod figures;
pub mod january;
pub mod seeds;
pub mod select;
pub mod stats;
mod tables;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use octopus_building::Kpis;
use serde::Deserialize;

use seeds::SeedRow;

use error::invalid;
pub use error::{Error, Result};
pub use figures::draw_figures;

/// The OCTOPUS paper's figures (Ding, Du and Cerpa, BuildSys 2019) that the
/// report sets beside ours: its rule-based rows for Chicago and the
/// average, January and July savings of BDQ.
pub mod paper {
    /// Chicago rule-based, per month: PMV mean and violation rate,
    /// illuminance mean (lux), CO2 mean (ppm), energy (kWh).
    pub const RULE_BASED_CHICAGO: [(&str, f64, f64, f64, f64, f64); 2] =
        [("January", -0.28, 0.031, 583.0, 610.0, 3849.0), ("July", -0.15, 0.0, 637.0, 638.0, 3310.0)];
    /// BDQ's energy saving against rule-based and against DDQN-HVAC.
    pub const SAVINGS: [(&str, f64, f64); 3] =
        [("January", 0.1005, 0.039), ("July", 0.176, 0.117), ("average", 0.1426, 0.081)];
}

/// The targets of the experiments issues.
pub const TARGET_VS_RULE_BASED: f64 = 0.14;
pub const TARGET_VS_DDQN: f64 = 0.08;
pub const TARGET_PMV_POINTS: f64 = 0.03;
pub const TARGET_OTHER_VIOLATION: f64 = 0.02;

#[derive(Debug, Clone, Deserialize)]
pub struct Comfort {
    pub mean: f64,
    pub std: f64,
    pub violation_rate: f64,
}

/// The part of a run's `summary.json` the report reads.
#[derive(Debug, Clone, Deserialize)]
pub struct RunSummary {
    pub weather: String,
    pub period: String,
    pub controller: String,
    pub energy_kwh: f64,
    pub hvac_kwh: f64,
    pub lights_kwh: f64,
    /// HVAC by part; None in summaries written before it was measured.
    #[serde(default)]
    pub heating_kwh: Option<f64>,
    #[serde(default)]
    pub cooling_kwh: Option<f64>,
    #[serde(default)]
    pub fans_kwh: Option<f64>,
    pub pmv: Comfort,
    pub illuminance: Comfort,
    pub co2: Comfort,
    /// BOPTEST's KPIs; None in summaries written before they were measured.
    #[serde(default)]
    pub kpis: Option<Kpis>,
}

/// One controller of a comparison: its summary and its daily energy.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    pub name: String,
    pub summary: RunSummary,
    /// (day of the period, kWh), in order; empty where the data has no
    /// `daily.csv`.
    pub daily_kwh: Vec<(String, f64)>,
}

#[derive(Debug, Clone)]
pub struct Comparison {
    pub name: String,
    pub controllers: Vec<ControllerRun>,
}

impl Comparison {
    pub fn get(&self, name: &str) -> Option<&ControllerRun> {
        self.controllers.iter().find(|c| c.name == name)
    }

    /// The fraction of `baseline`'s energy that `controller` saves.
    pub fn saved(&self, controller: &str, baseline: &str) -> Option<f64> {
        saving(self.get(controller)?.summary.energy_kwh, self.get(baseline)?.summary.energy_kwh)
    }

    /// "Chicago O'Hare TMY3, January 2017".
    pub fn case(&self) -> String {
        let first = &self.controllers[0].summary;
        format!("{}, {}", first.weather, first.period)
    }

    /// "Chicago January" for a main or held-out case (`main-chicago-january`,
    /// `heldout-chicago-january`), else the weather and period in full.
    pub fn label(&self) -> String {
        self.name
            .strip_prefix("main-")
            .or_else(|| self.name.strip_prefix("heldout-"))
            .and_then(|rest| rest.split_once('-'))
            .map(|(city, period)| format!("{} {}", seeds::capitalised(city), seeds::capitalised(period)))
            .unwrap_or_else(|| self.case())
    }
}

/// One episode of a training run, as `episodes.csv` has it.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    pub episode: u64,
    pub period: String,
    pub total_reward: f64,
    pub energy_kwh: f64,
    pub wall_s: f64,
}

#[derive(Debug, Clone)]
pub struct TrainingRun {
    pub name: String,
    pub episodes: Vec<Episode>,
}

/// One snapshot that `scripts/experiments.sh select` ran on validation
/// weather, as its ranking holds it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Candidate {
    pub rank: u32,
    pub run: String,
    pub episodes: u64,
    pub january_kwh: f64,
    pub july_kwh: f64,
    pub january_pmv_violation: f64,
    pub july_pmv_violation: f64,
    pub january_illuminance_violation: f64,
    pub july_illuminance_violation: f64,
    pub co2_violation: f64,
    /// The mean over both months of its energy over rule-based's.
    pub energy_vs_rule_based: f64,
    /// How far it is outside the comfort limits, summed (0: within them).
    pub outside_limits: f64,
    /// The same on the second validation weather, which only the
    /// candidates within the limits on the first run on (None for the
    /// others, and in rankings made before there was a second).
    #[serde(default)]
    pub second_outside_limits: Option<f64>,
}

/// The cities and agents of the main table, in the report's order.
pub const CITIES: [&str; 2] = ["chicago", "merced"];
pub const AGENTS: [&str; 2] = ["bdq", "ddqn-hvac"];

/// Everything the data folder holds that the report reads.
#[derive(Debug, Default)]
pub struct Data {
    /// The main runs of every city and agent, by (city, agent).
    pub training: BTreeMap<(String, String), Vec<TrainingRun>>,
    /// `select`'s rankings of the main agents, by (city, agent).
    pub selection: BTreeMap<(String, String), Vec<Candidate>>,
    pub main: Vec<Comparison>,
    /// The main table's cases on held-out weather.
    pub held_out: Vec<Comparison>,
    pub ablation: Vec<Comparison>,
    pub rho: Vec<Comparison>,
    pub settings: Vec<Comparison>,
    pub seeds: Vec<SeedRow>,
    pub budget: Vec<january::BudgetRow>,
    pub branches: Vec<january::BranchRow>,
}

/// The fraction of a baseline's energy that a controller using `ours`
/// saves; None when the baseline used none.
pub fn saving(ours_kwh: f64, baseline_kwh: f64) -> Option<f64> {
    (baseline_kwh > 0.0).then(|| (baseline_kwh - ours_kwh) / baseline_kwh)
}

/// Reads the data folder; the main cases and the seeds must be there, the
/// sweeps may be absent.
pub fn read_data(folder: &Path) -> Result<Data> {
    let mut data = Data::default();
    for city in CITIES {
        for agent in AGENTS {
            let key = (city.to_owned(), agent.to_owned());
            let mut runs = Vec::new();
            for path in files(&folder.join("training"), "csv")? {
                let name = stem(&path)?;
                if seeds::is_main_run(&name, city, agent) {
                    runs.push(read_training(&path, name)?);
                }
            }
            if runs.is_empty() {
                invalid!("{}: no training runs of {city}-{agent}", folder.join("training").display());
            }
            // Seed 0 first, then by seed.
            runs.sort_by_key(|run| run.name.rsplit_once("-seed").and_then(|(_, n)| n.parse::<u64>().ok()).unwrap_or(0));
            data.training.insert(key.clone(), runs);
            let ranking = folder.join("selection").join(format!("{city}-{agent}-ranking.csv"));
            if ranking.is_file() {
                let candidates = csv::Reader::from_path(&ranking)
                    .and_then(|mut reader| reader.deserialize().collect::<Result<Vec<Candidate>, _>>())
                    .map_err(Error::table(&ranking))?;
                data.selection.insert(key, candidates);
            }
        }
    }
    for path in folders(&folder.join("comparisons"))? {
        let name = stem(&path)?;
        let comparison = read_comparison(&path, name.clone())?;
        if let Some(label) = name.strip_prefix("ablation-") {
            data.ablation.push(Comparison { name: label.to_owned(), ..comparison });
        } else if let Some(label) = name.strip_prefix("rho-") {
            data.rho.push(Comparison { name: label.to_owned(), ..comparison });
        } else if let Some(label) = name.strip_prefix("settings-") {
            data.settings.push(Comparison { name: label.to_owned(), ..comparison });
        } else if name.starts_with("heldout-") {
            data.held_out.push(comparison);
        } else if name.starts_with("main-") {
            if let Some(run) = comparison.controllers.iter().find(|c| c.daily_kwh.is_empty()) {
                invalid!(
                    "{}: {} has no daily energy in daily.csv, which the daily figure needs",
                    path.display(),
                    run.name
                );
            }
            data.main.push(comparison);
        } else {
            invalid!("{}: a comparison is named main-, heldout-, ablation-, rho- or settings-…", path.display());
        }
    }
    if data.main.is_empty() {
        invalid!("{}: no main comparisons (comparisons/main-CITY-PERIOD)", folder.display());
    }
    data.seeds = seeds::read_seeds(&folder.join("seeds.csv"))?;
    data.budget = january::read_optional(&folder.join("budget.csv"))?;
    data.branches = january::read_optional(&folder.join("branches.csv"))?;
    Ok(data)
}

/// The entries of `folder` whose name ends in `.ext`, sorted.
fn files(folder: &Path, ext: &str) -> Result<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(folder)
        .and_then(|entries| entries.map(|entry| entry.map(|e| e.path())).collect())
        .map_err(Error::read(folder))?;
    paths.retain(|p| p.extension().is_some_and(|e| e == ext));
    paths.sort();
    Ok(paths)
}

/// The folders in `folder`, sorted.
fn folders(folder: &Path) -> Result<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(folder)
        .and_then(|entries| entries.map(|entry| entry.map(|e| e.path())).collect())
        .map_err(Error::read(folder))?;
    paths.retain(|p| p.is_dir());
    paths.sort();
    Ok(paths)
}

fn stem(path: &Path) -> Result<String> {
    path.file_stem()
        .and_then(|n| n.to_str())
        .map(str::to_owned)
        .ok_or_else(|| Error::Invalid(format!("{}: not a UTF-8 name", path.display())))
}

fn read_training(path: &Path, name: String) -> Result<TrainingRun> {
    let mut reader = csv::Reader::from_path(path).map_err(Error::table(path))?;
    let headers = reader.headers().map_err(Error::table(path))?.clone();
    let column = |wanted: &str| column(&headers, wanted, path);
    let (episode, period, reward, energy, wall) =
        (column("episode")?, column("period")?, column("total_reward")?, column("energy_kwh")?, column("wall_s")?);
    let mut episodes = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let record = record.map_err(|source| Error::Row { path: path.to_owned(), row: line + 2, source })?;
        let number = |i: usize| -> Result<f64> {
            record[i].parse().map_err(|error| {
                Error::Invalid(format!("{}: row {}: {:?}: {error}", path.display(), line + 2, &record[i]))
            })
        };
        episodes.push(Episode {
            episode: number(episode)? as u64,
            period: record[period].to_owned(),
            total_reward: number(reward)?,
            energy_kwh: number(energy)?,
            wall_s: number(wall)?,
        });
    }
    Ok(TrainingRun { name, episodes })
}

/// A comparison's summaries (`CONTROLLER.json`) and, where there is one,
/// its `daily.csv`.
fn read_comparison(folder: &Path, name: String) -> Result<Comparison> {
    let daily_path = folder.join("daily.csv");
    let mut daily: BTreeMap<String, Vec<(String, f64)>> = BTreeMap::new();
    if daily_path.is_file() {
        #[derive(Deserialize)]
        struct Day {
            controller: String,
            day: String,
            energy_kwh: f64,
        }
        let mut reader = csv::Reader::from_path(&daily_path).map_err(Error::table(&daily_path))?;
        for row in reader.deserialize() {
            let day: Day = row.map_err(Error::table(&daily_path))?;
            daily.entry(day.controller).or_default().push((day.day, day.energy_kwh));
        }
    }
    let mut controllers = Vec::new();
    for path in files(folder, "json")? {
        let text = std::fs::read_to_string(&path).map_err(Error::read(&path))?;
        let summary: RunSummary =
            serde_json::from_str(&text).map_err(|source| Error::Summary { path: path.clone(), source })?;
        let name = stem(&path)?;
        let daily_kwh = daily.remove(&name).unwrap_or_default();
        controllers.push(ControllerRun { name, summary, daily_kwh });
    }
    if controllers.is_empty() {
        invalid!("{}: a comparison has one CONTROLLER.json per controller, and this has none", folder.display());
    }
    if let Some(stray) = daily.keys().next() {
        invalid!("{}: daily energy of {stray}, which has no summary", daily_path.display());
    }
    controllers.sort_by_key(|c| controller_order(&c.name));
    Ok(Comparison { name, controllers })
}

/// Baselines first, then the agents.
fn controller_order(name: &str) -> (usize, String) {
    let rank = ["rule-based", "setback", "ddqn-hvac", "bdq"].iter().position(|n| *n == name).unwrap_or(4);
    (rank, name.to_owned())
}

/// The position of the `wanted` column of the CSV file at `path`.
fn column(headers: &csv::StringRecord, wanted: &str, path: &Path) -> Result<usize> {
    headers
        .iter()
        .position(|h| h == wanted)
        .ok_or_else(|| Error::Invalid(format!("{}: no {wanted} column", path.display())))
}

/// The template's placeholders and what each becomes.
pub const BLOCKS: [(&str, &str); 21] = [
    ("seeds-table", "the main table over seeds: the last agents' savings with 95 % intervals beside the choice"),
    ("last-vs-rule-based", "the last agents' mean saving against rule-based with its interval"),
    ("last-vs-setback", "the same against the setback"),
    ("last-vs-ddqn-hvac", "the same against DDQN-HVAC's last agents"),
    ("last-improvement", "the probability of improvement over DDQN-HVAC with its interval"),
    ("comfort-by-seed", "how many seeds of each agent keep every comfort limit, per case"),
    ("target", "whether the last agents meet the target, and by how much they miss it"),
    ("seeds-per-case", "the fewest seeds of an agent in a case"),
    ("main-table", "the chosen agents' comfort and energy beside the baselines (and the paper's rule-based rows)"),
    ("kpi-table", "BOPTEST's core KPIs of the main table's runs, where their summaries have them"),
    ("main-savings", "the chosen agents' savings, case by case"),
    ("held-out-table", "the main table on held-out weather"),
    ("held-out-savings", "the savings on held-out weather"),
    ("ablation", "the subsystem ablation"),
    ("rho", "the reward-weight rows"),
    ("selection", "how select chose each agent"),
    ("training", "the main runs: seeds, episodes and wall time"),
    ("energy-breakdown", "the main cases' energy by end use, and BDQ's difference to DDQN-HVAC in each"),
    ("branch-swap", "what handing each BDQ branch to the rule book changes in its energy"),
    ("budget-table", "BDQ against DDQN-HVAC at 80, 160 and 240 episodes, with intervals"),
    ("budget-verdict", "the committed budget rule applied to the curve"),
];

/// The template with every `{{block}}` replaced; an unknown or unclosed
/// placeholder is an error that names it.
pub fn readme(data: &Data, template: &str) -> Result<String> {
    let cases = seeds::cases(&data.seeds, &data.main)?;
    let mut text = String::with_capacity(template.len() * 2);
    let mut rest = template;
    while let Some(start) = rest.find("{{") {
        text.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let Some(end) = after.find("}}") else { invalid!("an unclosed {{{{ at {:?}", &after[..after.len().min(30)]) };
        text.push_str(&block(data, &cases, &after[..end])?);
        rest = &after[end + 2..];
    }
    text.push_str(rest);
    Ok(text)
}

/// Where another document carries a block: between `<!-- report: NAME -->`
/// and `<!-- /report -->`, each on a line of its own.
const REGION_START: &str = "<!-- report: ";
const REGION_END: &str = "<!-- /report -->";

/// `document` with each marked region's lines replaced by its block, so
/// that a document beside the README (the top-level README's result at a
/// glance) shows the same generated text.
pub fn update_regions(data: &Data, document: &str) -> Result<String> {
    let cases = seeds::cases(&data.seeds, &data.main)?;
    let mut text = String::with_capacity(document.len());
    let mut lines = document.split_inclusive('\n');
    while let Some(line) = lines.next() {
        text.push_str(line);
        let Some(name) = line.trim().strip_prefix(REGION_START).and_then(|r| r.strip_suffix("-->")) else {
            continue;
        };
        text.push_str(&block(data, &cases, name.trim())?);
        text.push('\n');
        loop {
            let Some(inner) = lines.next() else { invalid!("the region {} has no {REGION_END}", name.trim()) };
            if inner.trim() == REGION_END {
                text.push_str(inner);
                break;
            }
        }
    }
    Ok(text)
}

fn block(data: &Data, cases: &[seeds::CaseSeeds], name: &str) -> Result<String> {
    Ok(match name {
        "seeds-table" => tables::block(|t| seeds::main_table(t, cases, &data.main)),
        "comfort-by-seed" => tables::block(|t| seeds::comfort_table(t, cases)),
        "target" => seeds::target(cases),
        "seeds-per-case" => cases.iter().map(|c| c.bdq.len().min(c.ddqn.len())).min().unwrap_or(0).to_string(),
        "last-vs-rule-based" => seeds::mean_saving_text(cases, seeds::Baseline::RuleBased),
        "last-vs-setback" => seeds::mean_saving_text(cases, seeds::Baseline::Setback),
        "last-vs-ddqn-hvac" => seeds::mean_saving_text(cases, seeds::Baseline::DdqnHvac),
        "last-improvement" => seeds::improvement(&cases.iter().collect::<Vec<_>>()).plain(),
        "main-table" => tables::block(|t| tables::main_table(t, &data.main)),
        "kpi-table" => tables::block(|t| tables::kpi_table(t, &data.main)),
        "main-savings" => tables::block(|t| tables::savings_table(t, &data.main, tables::PaperRows::Beside)),
        "held-out-table" => tables::block(|t| tables::main_table(t, &data.held_out)),
        "held-out-savings" => tables::block(|t| tables::savings_table(t, &data.held_out, tables::PaperRows::Without)),
        "ablation" => tables::block(|t| tables::subsystem_table(t, &data.ablation)),
        "rho" => tables::block(|t| tables::subsystem_table(t, &data.rho)),
        "selection" => tables::block(|t| tables::selection_table(t, &data.selection)),
        "training" => tables::block(|t| tables::training_table(t, &data.training)),
        "energy-breakdown" => tables::block(|t| january::breakdown_table(t, &data.main)),
        "branch-swap" => tables::block(|t| january::branch_table(t, &data.branches, &data.seeds, &data.main)),
        "budget-table" => tables::block(|t| january::budget_table(t, &january::budget_curve(&data.budget))),
        "budget-verdict" => january::budget_verdict(&january::budget_curve(&data.budget)),
        other => invalid!(
            "no block {{{{{other}}}}}; the blocks are {}",
            BLOCKS.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(", ")
        ),
    })
}

#[cfg(test)]
mod tests;
