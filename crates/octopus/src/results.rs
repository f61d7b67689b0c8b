//! `octopus report`: the results README and its figures, from training runs
//! and comparisons that earlier commands wrote, beside the OCTOPUS paper's
//! numbers. It runs nothing: every figure is read back from the folders.
//!
//! A RUN is either
//! - a training run (`octopus train --out`): `episodes.csv`, and a
//!   `checkpoint/state.json` naming the agent; or
//! - a comparison (`octopus compare --out`): one folder per controller, each
//!   with `summary.json` and `steps.csv`.
//!
//! A comparison's folder name sorts it: `ablation-LABEL` goes to the
//! subsystem ablation, `rho-LABEL` to the reward-weight table,
//! `settings-LABEL` to the table of settings (the paper's against ours),
//! `heldout-LABEL` to the main table's twin on weather no agent trained on
//! (`compare --weather-seed`), any other name to the main table.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context, Result};
use plotters::prelude::*;
use serde::Deserialize;

use crate::cli::ReportArgs;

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

/// The targets of the experiments issue.
const TARGET_VS_RULE_BASED: f64 = 0.14;
const TARGET_VS_DDQN: f64 = 0.08;
const TARGET_PMV_POINTS: f64 = 0.03;
const TARGET_OTHER_VIOLATION: f64 = 0.02;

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
    pub pmv: Comfort,
    pub illuminance: Comfort,
    pub co2: Comfort,
}

/// One controller of a comparison: its summary and its daily energy.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    pub name: String,
    pub summary: RunSummary,
    /// (day of the period, kWh), in order.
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
}

#[derive(Debug, Clone)]
pub struct TrainingRun {
    pub name: String,
    pub kind: String,
    /// (episode, period, total reward, energy kWh, wall s).
    pub episodes: Vec<(u64, String, f64, f64, f64)>,
    /// `selection-ranking.csv`, when `scripts/experiments.sh select` chose
    /// this run's agent among snapshots: its candidates, best first.
    pub selection: Vec<Candidate>,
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

/// "yes" for a candidate no distance outside the comfort limits.
fn within(outside_limits: f64) -> &'static str {
    if outside_limits == 0.0 {
        "yes"
    } else {
        "no"
    }
}

impl Candidate {
    /// "yes" or "no" on the second validation weather, "–" where it did
    /// not run there.
    fn on_second_weather(&self) -> &'static str {
        match self.second_outside_limits {
            None => "–",
            Some(outside) => within(outside),
        }
    }
}

/// Everything the RUN folders hold.
#[derive(Debug, Default)]
pub struct Runs {
    pub training: Vec<TrainingRun>,
    pub main: Vec<Comparison>,
    pub ablation: Vec<Comparison>,
    pub rho: Vec<Comparison>,
    pub settings: Vec<Comparison>,
    /// The main table's cases on held-out weather.
    pub held_out: Vec<Comparison>,
}

/// The fraction of a baseline's energy that a controller using `ours`
/// saves; None when the baseline used none.
pub fn saving(ours_kwh: f64, baseline_kwh: f64) -> Option<f64> {
    (baseline_kwh > 0.0).then(|| (baseline_kwh - ours_kwh) / baseline_kwh)
}

pub fn command(args: ReportArgs) -> Result<()> {
    let runs = read_runs(&args.runs)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let figures = draw_figures(&runs, &args.out)?;
    let notes = args
        .notes
        .as_ref()
        .map(|path| std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display())))
        .transpose()?;
    let readme = readme(&runs, &figures, notes.as_deref());
    let path = args.out.join("README.md");
    std::fs::write(&path, readme).with_context(|| format!("cannot write {}", path.display()))?;
    println!("octopus report: {} and {} figures in {}", path.display(), figures.len(), args.out.display());
    Ok(())
}

pub fn read_runs(folders: &[PathBuf]) -> Result<Runs> {
    ensure!(!folders.is_empty(), "report needs at least one RUN folder");
    let mut runs = Runs::default();
    for folder in folders {
        let name = folder
            .file_name()
            .and_then(|n| n.to_str())
            .with_context(|| format!("{}: a folder name is needed", folder.display()))?
            .to_owned();
        if folder.join("episodes.csv").is_file() {
            runs.training.push(read_training(folder, name)?);
            continue;
        }
        let comparison = read_comparison(folder, name.clone())?;
        if let Some(label) = name.strip_prefix("ablation-") {
            runs.ablation.push(Comparison { name: label.to_owned(), ..comparison });
        } else if let Some(label) = name.strip_prefix("rho-") {
            runs.rho.push(Comparison { name: label.to_owned(), ..comparison });
        } else if let Some(label) = name.strip_prefix("settings-") {
            runs.settings.push(Comparison { name: label.to_owned(), ..comparison });
        } else if name.starts_with("heldout-") {
            runs.held_out.push(comparison);
        } else {
            // Only the main cases' daily energy is drawn; the other
            // comparisons may come back from the committed summaries alone.
            if let Some(run) = comparison.controllers.iter().find(|c| c.daily_kwh.is_empty()) {
                bail!("{}: {} has no steps.csv, which the daily energy figure needs", folder.display(), run.name);
            }
            runs.main.push(comparison);
        }
    }
    Ok(runs)
}

fn read_training(folder: &Path, name: String) -> Result<TrainingRun> {
    let path = folder.join("episodes.csv");
    let mut reader = csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let headers = reader.headers()?.clone();
    let column = |wanted: &str| column(&headers, wanted, &path);
    let (episode, period, reward, energy, wall) =
        (column("episode")?, column("period")?, column("total_reward")?, column("energy_kwh")?, column("wall_s")?);
    let mut episodes = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let record = record.with_context(|| format!("{}: row {}", path.display(), line + 2))?;
        let number = |i: usize| -> Result<f64> {
            record[i].parse().with_context(|| format!("{}: row {}: {:?}", path.display(), line + 2, &record[i]))
        };
        episodes.push((
            number(episode)? as u64,
            record[period].to_owned(),
            number(reward)?,
            number(energy)?,
            number(wall)?,
        ));
    }
    // A run rebuilt from the committed data (`scripts/experiments.sh
    // restore`) has no checkpoint left, only the kind it was trained as.
    let kind = std::fs::read_to_string(folder.join("checkpoint").join("state.json"))
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
        .and_then(|state| state["kind"].as_str().map(str::to_owned))
        .or_else(|| std::fs::read_to_string(folder.join("kind")).ok().map(|kind| kind.trim().to_owned()))
        .unwrap_or_else(|| "?".into());
    let ranking = folder.join("selection-ranking.csv");
    let selection = if ranking.is_file() {
        csv::Reader::from_path(&ranking)
            .and_then(|mut reader| reader.deserialize().collect::<Result<Vec<Candidate>, _>>())
            .with_context(|| format!("cannot read {}", ranking.display()))?
    } else {
        Vec::new()
    };
    Ok(TrainingRun { name, kind, episodes, selection })
}

fn read_comparison(folder: &Path, name: String) -> Result<Comparison> {
    let entries = std::fs::read_dir(folder).with_context(|| format!("cannot read {}", folder.display()))?;
    let mut controllers = Vec::new();
    for entry in entries {
        let dir = entry?.path();
        let summary_path = dir.join("summary.json");
        if !summary_path.is_file() {
            continue;
        }
        let text = std::fs::read_to_string(&summary_path)?;
        let summary: RunSummary =
            serde_json::from_str(&text).with_context(|| format!("{}: not a run summary", summary_path.display()))?;
        let steps = dir.join("steps.csv");
        let daily_kwh = if steps.is_file() { daily_energy(&steps)? } else { Vec::new() };
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_owned();
        controllers.push(ControllerRun { name, summary, daily_kwh });
    }
    if controllers.is_empty() {
        bail!(
            "{} is neither a training run (episodes.csv) nor a comparison (folders with summary.json)",
            folder.display()
        );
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
    headers.iter().position(|h| h == wanted).with_context(|| format!("{}: no {wanted} column", path.display()))
}

/// Energy per calendar day from a run's `steps.csv`.
fn daily_energy(path: &Path) -> Result<Vec<(String, f64)>> {
    let mut reader = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let headers = reader.headers()?.clone();
    let (datetime, energy) = (column(&headers, "datetime", path)?, column(&headers, "energy_kwh", path)?);
    let mut days: Vec<(String, f64)> = Vec::new();
    for record in reader.records() {
        let record = record?;
        // A step is stamped with its end: the one ending at 0:00 belongs to
        // the day before, so the day is that of the step's start.
        let stamp = &record[datetime];
        let end = chrono::NaiveDateTime::parse_from_str(stamp, "%Y-%m-%d %H:%M:%S")
            .with_context(|| format!("{}: datetime {stamp:?}", path.display()))?;
        let day = (end - chrono::Duration::seconds(1)).date().to_string();
        let kwh: f64 =
            record[energy].parse().with_context(|| format!("{}: energy {:?}", path.display(), &record[energy]))?;
        match days.last_mut() {
            Some((last, total)) if *last == day => *total += kwh,
            _ => days.push((day, kwh)),
        }
    }
    Ok(days)
}

fn percent(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn signed_percent(x: Option<f64>) -> String {
    x.map(|x| format!("{:+.1} %", 100.0 * x)).unwrap_or_else(|| "–".into())
}

/// The paper's Chicago rule-based row for a period label ("January 2017").
fn paper_rule_based(case: &RunSummary) -> Option<(f64, f64, f64, f64, f64)> {
    if !case.weather.contains("Chicago") {
        return None;
    }
    paper::RULE_BASED_CHICAGO
        .iter()
        .find(|(month, ..)| case.period.starts_with(month))
        .map(|&(_, pmv, violation, lux, co2, kwh)| (pmv, violation, lux, co2, kwh))
}

/// The README; `notes` (the experimenter's own text: budgets, what was
/// tried, why numbers differ from the paper's) goes after the introduction.
pub fn readme(runs: &Runs, figures: &[PathBuf], notes: Option<&str>) -> String {
    let mut text = String::new();
    let _ = writeln!(text, "# OCTOPUS office: results\n");
    let _ = writeln!(
        text,
        "Written by `octopus report` from the run folders named below; every number is read back from \
         their `summary.json`, `steps.csv` and `episodes.csv`. The paper is Ding, Du and Cerpa, \
         \"OCTOPUS: Deep Reinforcement Learning for Holistic Smart Building Control\", BuildSys 2019.\n"
    );
    if let Some(notes) = notes {
        let _ = writeln!(text, "{}\n", notes.trim_end());
    }
    main_table(&mut text, &runs.main, "Human comfort and energy (the paper's Table of comfort and energy)");
    savings_table(&mut text, &runs.main, "BDQ's energy saving");
    main_table(&mut text, &runs.held_out, "Human comfort and energy on held-out weather");
    savings_table(&mut text, &runs.held_out, "BDQ's energy saving on held-out weather");
    subsystem_table(&mut text, "Subsystem ablation", &runs.ablation);
    subsystem_table(&mut text, "Reward weights ρ", &runs.rho);
    subsystem_table(&mut text, "Settings: the paper's and ours", &runs.settings);
    training_table(&mut text, &runs.training);
    selection_table(&mut text, &runs.training);
    if !figures.is_empty() {
        let _ = writeln!(text, "## Figures\n");
        for figure in figures {
            let name = figure.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            let _ = writeln!(text, "![{name}]({name})\n");
        }
    }
    text
}

fn main_table(text: &mut String, comparisons: &[Comparison], title: &str) {
    if comparisons.is_empty() {
        return;
    }
    let _ = writeln!(text, "## {title}\n");
    let _ = writeln!(
        text,
        "Greedy runs on the unperturbed TMY3 unless the case says otherwise. PMV, illuminance (lux) and \
         CO2 (ppm): mean ± standard deviation over occupied steps, then the share of occupied steps \
         outside |PMV| ≤ 0.5, 500–1000 lux, 400–1000 ppm.\n"
    );
    let _ = writeln!(
        text,
        "| case | controller | PMV | PMV viol. | illuminance | lux viol. | CO2 | CO2 viol. | energy kWh |"
    );
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|");
    for comparison in comparisons {
        let case = comparison.case();
        for run in &comparison.controllers {
            let s = &run.summary;
            let _ = writeln!(
                text,
                "| {case} | {} | {:+.2} ± {:.2} | {} | {:.0} ± {:.0} | {} | {:.0} ± {:.0} | {} | {:.0} |",
                run.name,
                s.pmv.mean,
                s.pmv.std,
                percent(s.pmv.violation_rate),
                s.illuminance.mean,
                s.illuminance.std,
                percent(s.illuminance.violation_rate),
                s.co2.mean,
                s.co2.std,
                percent(s.co2.violation_rate),
                s.energy_kwh
            );
        }
        if let Some((pmv, violation, lux, co2, kwh)) = paper_rule_based(&comparison.controllers[0].summary) {
            let _ = writeln!(
                text,
                "| {case} | *paper's rule-based* | {pmv:+.2} | {} | {lux:.0} | – | {co2:.0} | – | {kwh:.0} |",
                percent(violation)
            );
        }
    }
    let _ = writeln!(text);
}

fn savings_table(text: &mut String, comparisons: &[Comparison], title: &str) {
    let with_bdq: Vec<&Comparison> = comparisons.iter().filter(|c| c.get("bdq").is_some()).collect();
    if with_bdq.is_empty() {
        return;
    }
    let _ = writeln!(text, "## {title}\n");
    let _ = writeln!(text, "| case | vs rule-based | vs DDQN-HVAC | vs setback | PMV viol. − rule-based | lux viol. | CO2 viol. | target |");
    let _ = writeln!(text, "|---|---|---|---|---|---|---|---|");
    let mut sums = [0.0; 3];
    let mut counts = [0usize; 3];
    for comparison in &with_bdq {
        let bdq = &comparison.get("bdq").expect("filtered").summary;
        let savings = [
            comparison.saved("bdq", "rule-based"),
            comparison.saved("bdq", "ddqn-hvac"),
            comparison.saved("bdq", "setback"),
        ];
        for (k, saving) in savings.iter().enumerate() {
            if let Some(saving) = saving {
                sums[k] += saving;
                counts[k] += 1;
            }
        }
        let pmv_points = comparison.get("rule-based").map(|rb| bdq.pmv.violation_rate - rb.summary.pmv.violation_rate);
        let comfort_kept = pmv_points.is_some_and(|p| p <= TARGET_PMV_POINTS)
            && bdq.illuminance.violation_rate <= TARGET_OTHER_VIOLATION
            && bdq.co2.violation_rate <= TARGET_OTHER_VIOLATION;
        let _ = writeln!(
            text,
            "| {} | {} | {} | {} | {} | {} | {} | comfort {} |",
            comparison.case(),
            signed_percent(savings[0]),
            signed_percent(savings[1]),
            signed_percent(savings[2]),
            pmv_points.map(|p| format!("{:+.1} points", 100.0 * p)).unwrap_or_else(|| "–".into()),
            percent(bdq.illuminance.violation_rate),
            percent(bdq.co2.violation_rate),
            if comfort_kept { "kept" } else { "**missed**" }
        );
    }
    let mean = |k: usize| (counts[k] > 0).then(|| sums[k] / counts[k] as f64);
    let (vs_rule, vs_ddqn) = (mean(0), mean(1));
    let met = vs_rule.is_some_and(|s| s >= TARGET_VS_RULE_BASED) && vs_ddqn.is_some_and(|s| s >= TARGET_VS_DDQN);
    let _ = writeln!(
        text,
        "| **average** | **{}** | **{}** | **{}** | | | | energy {} |",
        signed_percent(vs_rule),
        signed_percent(vs_ddqn),
        signed_percent(mean(2)),
        if met { "met" } else { "**missed**" }
    );
    for (label, vs_rule, vs_ddqn) in paper::SAVINGS {
        let _ = writeln!(
            text,
            "| *paper, {label}* | {} | {} | – | | | | |",
            signed_percent(Some(vs_rule)),
            signed_percent(Some(vs_ddqn))
        );
    }
    let _ = writeln!(
        text,
        "\nTarget: at least {} less energy than rule-based and {} less than DDQN-HVAC on average, with \
         PMV violation at most {:.0} points above rule-based and illuminance and CO2 violation at most {} \
         in every case.\n",
        percent(TARGET_VS_RULE_BASED),
        percent(TARGET_VS_DDQN),
        100.0 * TARGET_PMV_POINTS,
        percent(TARGET_OTHER_VIOLATION)
    );
}

fn subsystem_table(text: &mut String, title: &str, comparisons: &[Comparison]) {
    if comparisons.is_empty() {
        return;
    }
    let _ = writeln!(text, "## {title}\n");
    let _ = writeln!(
        text,
        "BDQ's greedy run beside the rule-based run of the same case. Where the paper has rows for \
         this table, they are not in the project's references, so only ours are shown.\n"
    );
    let _ = writeln!(text, "| row | case | energy kWh | saved vs rule-based | PMV viol. | lux viol. | CO2 viol. |");
    let _ = writeln!(text, "|---|---|---|---|---|---|---|");
    for comparison in comparisons {
        let Some(bdq) = comparison.get("bdq") else { continue };
        let s = &bdq.summary;
        let _ = writeln!(
            text,
            "| {} | {} | {:.0} | {} | {} | {} | {} |",
            comparison.name,
            comparison.case(),
            s.energy_kwh,
            signed_percent(comparison.saved("bdq", "rule-based")),
            percent(s.pmv.violation_rate),
            percent(s.illuminance.violation_rate),
            percent(s.co2.violation_rate)
        );
    }
    let _ = writeln!(text);
}

fn training_table(text: &mut String, training: &[TrainingRun]) {
    if training.is_empty() {
        return;
    }
    let _ = writeln!(text, "## Training runs\n");
    let _ = writeln!(text, "| run | agent | episodes | EnergyPlus + learner wall time | last episode's reward |");
    let _ = writeln!(text, "|---|---|---|---|---|");
    for run in training {
        let wall: f64 = run.episodes.iter().map(|e| e.4).sum();
        let last = run.episodes.last().map(|e| format!("{:.0} ({})", e.2, e.1)).unwrap_or_else(|| "–".into());
        let _ = writeln!(text, "| {} | {} | {} | {:.0} s | {last} |", run.name, run.kind, run.episodes.len(), wall);
    }
    let _ = writeln!(text);
}

/// How many of a ranking's best candidates the report shows, besides each
/// seed's last snapshot.
const CANDIDATES_SHOWN: u32 = 5;

fn selection_table(text: &mut String, training: &[TrainingRun]) {
    let chosen: Vec<&TrainingRun> = training.iter().filter(|run| !run.selection.is_empty()).collect();
    if chosen.is_empty() {
        return;
    }
    let _ = writeln!(
        text,
        "## Choosing each agent on validation weather
"
    );
    let _ = writeln!(
        text,
        "`scripts/experiments.sh select` ran every kept snapshot of each agent's runs (all its seeds) greedily in \
         January and July on validation weather (seed 1,000,001, neither trained on nor the held-out seed). \
         Candidates within the comfort limits (PMV violation at most rule-based's + 3 points, illuminance and CO2 \
         at most 2 %, in both months) ran on a second validation weather (seed 1,000,002) too, where the limits \
         are rule-based's there. Those within the limits on both rank first, by their mean energy relative to \
         rule-based on the first; the others after them, by how far outside the limits they are on both. \
         \"–\": not run on the second weather (outside the limits on the first, or ranked before select ran a \
         second). Rank 1 is the agent of the tables above. Shown: the best {CANDIDATES_SHOWN} and each run's \
         last snapshot.\n"
    );
    for run in chosen {
        let _ = writeln!(text, "**{}** ({} candidates)\n", run.name, run.selection.len());
        let _ = writeln!(
            text,
            "| rank | run | episodes | January kWh | July kWh | PMV viol. Jan / Jul | lux viol. Jan / Jul | vs \
             rule-based | within limits | on the second weather too |"
        );
        let _ = writeln!(text, "|---|---|---|---|---|---|---|---|---|---|");
        let mut last: BTreeMap<&str, u64> = BTreeMap::new();
        for candidate in &run.selection {
            let episodes = last.entry(candidate.run.as_str()).or_default();
            *episodes = (*episodes).max(candidate.episodes);
        }
        for candidate in &run.selection {
            if candidate.rank > CANDIDATES_SHOWN && last[candidate.run.as_str()] != candidate.episodes {
                continue;
            }
            let _ = writeln!(
                text,
                "| {} | {} | {} | {:.0} | {:.0} | {} / {} | {} / {} | {} | {} | {} |",
                candidate.rank,
                candidate.run,
                candidate.episodes,
                candidate.january_kwh,
                candidate.july_kwh,
                percent(candidate.january_pmv_violation),
                percent(candidate.july_pmv_violation),
                percent(candidate.january_illuminance_violation),
                percent(candidate.july_illuminance_violation),
                signed_percent(Some(1.0 - candidate.energy_vs_rule_based)),
                within(candidate.outside_limits),
                candidate.on_second_weather()
            );
        }
        let _ = writeln!(text);
    }
}

const FONT: &str = "sans-serif";
/// Ten colours that stay apart (matplotlib's tab10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn register_font() -> Result<()> {
    static DEJAVU: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
    plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU)
        .map_err(|_| anyhow::anyhow!("the bundled DejaVu Sans font does not load"))
}

/// Draws every figure the runs allow; returns their paths.
pub fn draw_figures(runs: &Runs, out: &Path) -> Result<Vec<PathBuf>> {
    register_font()?;
    let mut figures = Vec::new();
    if !runs.training.is_empty() {
        let path = out.join("convergence.png");
        convergence(&runs.training, &path)?;
        figures.push(path);
    }
    for comparison in &runs.main {
        let path = out.join(format!("daily-energy-{}.png", comparison.name));
        daily(comparison, &path)?;
        figures.push(path);
    }
    for (comparisons, name, title) in
        [(&runs.ablation, "ablation.png", "Subsystem ablation"), (&runs.rho, "rho.png", "Reward weights ρ")]
    {
        if comparisons.iter().any(|c| c.get("bdq").is_some()) {
            let path = out.join(name);
            bars(comparisons, title, &path)?;
            figures.push(path);
        }
    }
    Ok(figures)
}

fn plot_error<E: std::fmt::Debug>(path: &Path) -> impl FnOnce(E) -> anyhow::Error + '_ {
    move |error| anyhow::anyhow!("cannot draw {}: {error:?}", path.display())
}

/// Total reward per episode of each training run, one line per run and period.
fn convergence(training: &[TrainingRun], path: &Path) -> Result<()> {
    let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for run in training {
        for (episode, period, reward, ..) in &run.episodes {
            series.entry(format!("{} · {period}", run.name)).or_default().push((*episode as f64, *reward));
        }
    }
    let (x_max, y_min, y_max) = series
        .values()
        .flatten()
        .fold((1.0f64, f64::MAX, f64::MIN), |(x, lo, hi), &(e, r)| (x.max(e), lo.min(r), hi.max(r)));
    let lines: Vec<(String, Vec<(f64, f64)>)> = series.into_iter().collect();
    let axes = Axes {
        title: "Reward per training episode".into(),
        x: ("episode", 0.0..x_max),
        y: ("total reward", y_min..y_max.max(y_min + 1.0)),
        legend: SeriesLabelPosition::LowerRight,
    };
    line_chart(&axes, &lines, path)
}

/// Daily energy of each controller of one comparison.
fn daily(comparison: &Comparison, path: &Path) -> Result<()> {
    let days = comparison.controllers.iter().map(|c| c.daily_kwh.len()).max().unwrap_or(1).max(1);
    let y_max = comparison.controllers.iter().flat_map(|c| c.daily_kwh.iter().map(|d| d.1)).fold(1.0f64, f64::max);
    let lines: Vec<(String, Vec<(f64, f64)>)> = comparison
        .controllers
        .iter()
        .map(|run| {
            let points = run.daily_kwh.iter().enumerate().map(|(day, &(_, kwh))| (day as f64 + 1.0, kwh)).collect();
            (run.name.clone(), points)
        })
        .collect();
    let axes = Axes {
        title: format!("Daily energy, {}", comparison.case()),
        x: ("day of the month", 1.0..days as f64),
        y: ("kWh", 0.0..y_max * 1.1),
        legend: SeriesLabelPosition::MiddleRight,
    };
    line_chart(&axes, &lines, path)
}

/// A line chart's caption, axes and legend corner.
struct Axes {
    title: String,
    x: (&'static str, std::ops::Range<f64>),
    y: (&'static str, std::ops::Range<f64>),
    legend: SeriesLabelPosition,
}

/// One labelled line per series, in the palette's colours.
fn line_chart(axes: &Axes, lines: &[(String, Vec<(f64, f64)>)], path: &Path) -> Result<()> {
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&axes.title, (FONT, 24))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(axes.x.1.clone(), axes.y.1.clone())
        .map_err(plot_error(path))?;
    chart
        .configure_mesh()
        .x_desc(axes.x.0)
        .y_desc(axes.y.0)
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error(path))?;
    for (k, (label, points)) in lines.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(2)))
            .map_err(plot_error(path))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(axes.legend.clone())
        .draw()
        .map_err(plot_error(path))?;
    root.present().map_err(plot_error(path))?;
    Ok(())
}

/// BDQ's saving against rule-based per row (ablation, ρ), as bars.
fn bars(comparisons: &[Comparison], title: &str, path: &Path) -> Result<()> {
    let rows: Vec<(String, f64)> =
        comparisons.iter().filter_map(|c| Some((c.name.clone(), c.saved("bdq", "rule-based")?))).collect();
    let (lo, hi) = rows.iter().fold((0.0f64, 0.0f64), |(lo, hi), r| (lo.min(100.0 * r.1), hi.max(100.0 * r.1)));
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{title}: BDQ's energy saving against rule-based"), (FONT, 24))
        .margin(15)
        .x_label_area_size(60)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..rows.len().max(1) as f64, (lo - 5.0)..(hi + 12.0))
        .map_err(plot_error(path))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        // Each bar carries its own label.
        .x_label_formatter(&|_| String::new())
        .y_desc("saved, %")
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_error(path))?;
    chart
        .draw_series(rows.iter().enumerate().map(|(k, (_, saved))| {
            let color = PALETTE[k % PALETTE.len()];
            Rectangle::new([(k as f64 + 0.15, 0.0), (k as f64 + 0.85, 100.0 * saved)], color.filled())
        }))
        .map_err(plot_error(path))?;
    // Name and value above each bar (above zero for a negative one), on
    // two lines so that neighbours do not overlap.
    let top = |saved: f64| 100.0 * saved.max(0.0);
    let span = hi + 12.0 - (lo - 5.0);
    chart
        .draw_series(rows.iter().enumerate().map(|(k, (label, saved))| {
            Text::new(label.clone(), (k as f64 + 0.1, top(*saved) + 0.09 * span), (FONT, 12))
        }))
        .map_err(plot_error(path))?;
    chart
        .draw_series(rows.iter().enumerate().map(|(k, (_, saved))| {
            Text::new(format!("{:+.1} %", 100.0 * saved), (k as f64 + 0.1, top(*saved) + 0.05 * span), (FONT, 12))
        }))
        .map_err(plot_error(path))?;
    root.present().map_err(plot_error(path))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(controller: &str, energy: f64, pmv_violation: f64) -> String {
        serde_json::json!({
            "weather": "Chicago O'Hare TMY3", "period": "January 2017", "controller": controller,
            "energy_kwh": energy, "hvac_kwh": energy - 10.0, "lights_kwh": 10.0,
            "pmv": {"mean": -0.3, "std": 0.1, "violation_rate": pmv_violation},
            "illuminance": {"mean": 510.0, "std": 5.0, "violation_rate": 0.0},
            "co2": {"mean": 700.0, "std": 50.0, "violation_rate": 0.0},
        })
        .to_string()
    }

    /// A comparison folder: each controller uses `energy` kWh over two days.
    fn comparison(dir: &Path, controllers: &[(&str, f64, f64)]) {
        for &(name, energy, violation) in controllers {
            let run = dir.join(name);
            std::fs::create_dir_all(&run).unwrap();
            std::fs::write(run.join("summary.json"), summary(name, energy, violation)).unwrap();
            // Two days of two steps; the step ending at 0:00 is the first day's.
            let half = energy / 4.0;
            let steps = format!(
                "time_s,datetime,energy_kwh\n43200,2017-01-01 12:00:00,{half}\n86400,2017-01-02 00:00:00,{half}\n\
                 129600,2017-01-02 12:00:00,{half}\n172800,2017-01-03 00:00:00,{half}\n"
            );
            std::fs::write(run.join("steps.csv"), steps).unwrap();
        }
    }

    #[test]
    fn the_report_reads_back_savings_days_and_episodes_and_draws_pngs() {
        let scratch = tempfile::tempdir().unwrap();
        let main = scratch.path().join("chicago-january");
        comparison(&main, &[("rule-based", 2000.0, 0.04), ("ddqn-hvac", 1800.0, 0.05), ("bdq", 1620.0, 0.06)]);
        let ablation = scratch.path().join("ablation-h");
        comparison(&ablation, &[("rule-based", 2000.0, 0.04), ("bdq", 1900.0, 0.05)]);
        let held_out = scratch.path().join("heldout-chicago-january");
        comparison(&held_out, &[("rule-based", 2100.0, 0.04), ("ddqn-hvac", 1900.0, 0.05), ("bdq", 1995.0, 0.06)]);
        let training = scratch.path().join("bdq-run");
        std::fs::create_dir_all(&training).unwrap();
        std::fs::write(
            training.join("episodes.csv"),
            "episode,weather,period,total_reward,energy_kwh,wall_s\n0,\"Chicago, varied\",January,-900,2500,10\n\
             1,\"Chicago, varied\",July,-400,1500,12\n",
        )
        .unwrap();
        let header = "rank,run,episodes,january_kwh,july_kwh,january_pmv_violation,july_pmv_violation,\
                      january_illuminance_violation,july_illuminance_violation,co2_violation,energy_vs_rule_based,\
                      outside_limits,second_outside_limits\n";
        let mut ranking = header.to_owned();
        for rank in 1..=7 {
            let (run, episodes) = if rank == 7 { ("bdq-run-seed1", 80) } else { ("bdq-run", 84 - 4 * rank) };
            // Rank 2 kept the limits on the first validation weather only.
            let second = match rank {
                1 => "0",
                2 => "0.013",
                _ => "",
            };
            ranking += &format!("{rank},{run},{episodes},1500,600,0.02,0.01,0.0,0.01,0,0.{},0,{second}\n", 70 + rank);
        }
        std::fs::write(training.join("selection-ranking.csv"), ranking).unwrap();

        let runs = read_runs(&[main, ablation, held_out, training]).unwrap();
        assert_eq!((runs.main.len(), runs.ablation.len(), runs.rho.len(), runs.training.len()), (1, 1, 0, 1));
        assert_eq!(runs.held_out.len(), 1);
        let comparison = &runs.main[0];
        assert_eq!(
            comparison.controllers.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
            ["rule-based", "ddqn-hvac", "bdq"]
        );
        assert!((comparison.saved("bdq", "rule-based").unwrap() - 0.19).abs() < 1e-12);
        assert!((comparison.saved("bdq", "ddqn-hvac").unwrap() - 0.1).abs() < 1e-12);
        let days: Vec<&str> = comparison.get("bdq").unwrap().daily_kwh.iter().map(|(d, _)| d.as_str()).collect();
        assert_eq!(days, ["2017-01-01", "2017-01-02"], "a step ending at 0:00 belongs to the day before");
        assert_eq!(runs.training[0].episodes[1], (1, "July".to_owned(), -400.0, 1500.0, 12.0));

        let out = scratch.path().join("results");
        std::fs::create_dir_all(&out).unwrap();
        let figures = draw_figures(&runs, &out).unwrap();
        let names: Vec<&str> = figures.iter().map(|f| f.file_name().unwrap().to_str().unwrap()).collect();
        assert_eq!(names, ["convergence.png", "daily-energy-chicago-january.png", "ablation.png"]);
        for figure in &figures {
            let bytes = std::fs::read(figure).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", figure.display());
        }
        let text = readme(&runs, &figures, Some("## Notes\n\nBudgets and caveats."));
        assert!(text.contains("\n## Notes\n\nBudgets and caveats.\n"), "{text}");
        assert!(text.contains("| Chicago O'Hare TMY3, January 2017 | +19.0 % | +10.0 % | – | +2.0 points |"), "{text}");
        assert!(text.contains("*paper's rule-based* | -0.28 | 3.1 % | 583 |"), "{text}");
        assert!(text.contains("| *paper, average* | +14.3 % | +8.1 % |"), "{text}");
        assert!(text.contains("| h | Chicago O'Hare TMY3, January 2017 | 1900 | +5.0 % |"), "{text}");
        assert!(text.contains("energy met"), "19 % and 10 % meet 14 % and 8 %: {text}");
        let held_out = &text[text.find("## BDQ's energy saving on held-out weather").expect("a held-out table")..];
        assert!(held_out.contains("| +5.0 % | -5.0 % |"), "{held_out}");
        assert!(held_out.contains("energy **missed**"), "{held_out}");
        let chosen = &text[text.find("## Choosing each agent").expect("a selection table")..];
        for (row, saved, second) in
            [("1 | bdq-run | 80", 29, "yes"), ("2 | bdq-run | 76", 28, "no"), ("7 | bdq-run-seed1 | 80", 23, "–")]
        {
            let line =
                format!("| {row} | 1500 | 600 | 2.0 % / 1.0 % | 0.0 % / 1.0 % | +{saved}.0 % | yes | {second} |");
            assert!(chosen.contains(&line), "{line} in {chosen}");
        }
        assert!(!chosen.contains("| 6 | bdq-run | 60 |"), "below the best five and not its run's last: {chosen}");
        assert!(chosen.contains("| 7 | bdq-run-seed1 | 80 |"), "a seed's last snapshot is shown: {chosen}");
    }

    #[test]
    fn a_folder_that_is_neither_run_nor_comparison_is_named() {
        let scratch = tempfile::tempdir().unwrap();
        let error = format!("{:#}", read_runs(&[scratch.path().to_owned()]).unwrap_err());
        assert!(error.contains("is neither a training run (episodes.csv) nor a comparison"), "{error}");
    }

    /// Guards the report rebuilt on a fresh machine: the sweep's comparisons
    /// come back from their committed summaries without steps.csv, and a
    /// training run without its checkpoint keeps the kind it was trained as.
    #[test]
    fn runs_rebuilt_from_the_committed_data_read_without_steps_or_checkpoint() {
        let scratch = tempfile::tempdir().unwrap();
        let ablation = scratch.path().join("ablation-h");
        comparison(&ablation, &[("rule-based", 2000.0, 0.04), ("bdq", 1900.0, 0.05)]);
        std::fs::remove_file(ablation.join("bdq").join("steps.csv")).unwrap();
        let training = scratch.path().join("chicago-ddqn-hvac");
        std::fs::create_dir_all(&training).unwrap();
        std::fs::write(training.join("episodes.csv"), "episode,period,total_reward,energy_kwh,wall_s\n0,July,-1,2,3\n")
            .unwrap();
        std::fs::write(training.join("kind"), "ddqn-hvac\n").unwrap();
        // Rankings committed before select ran a second validation weather.
        std::fs::write(
            training.join("selection-ranking.csv"),
            "rank,run,episodes,january_kwh,july_kwh,january_pmv_violation,july_pmv_violation,\
             january_illuminance_violation,july_illuminance_violation,co2_violation,energy_vs_rule_based,\
             outside_limits\n1,chicago-ddqn-hvac,80,1500,600,0.02,0.01,0.0,0.01,0,0.7,0\n",
        )
        .unwrap();

        let runs = read_runs(&[ablation.clone(), training]).unwrap();
        assert!(runs.ablation[0].get("bdq").unwrap().daily_kwh.is_empty());
        assert!((runs.ablation[0].saved("bdq", "rule-based").unwrap() - 0.05).abs() < 1e-12);
        assert_eq!(runs.training[0].kind, "ddqn-hvac");
        assert_eq!(runs.training[0].selection[0].second_outside_limits, None);

        // A main case is drawn day by day, so there it is an error.
        let main = scratch.path().join("main-chicago-january");
        comparison(&main, &[("rule-based", 2000.0, 0.04), ("bdq", 1900.0, 0.05)]);
        std::fs::remove_file(main.join("bdq").join("steps.csv")).unwrap();
        let error = format!("{:#}", read_runs(&[main]).unwrap_err());
        assert!(error.contains("bdq has no steps.csv, which the daily energy figure needs"), "{error}");
    }
}
