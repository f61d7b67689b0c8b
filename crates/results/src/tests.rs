use std::path::Path;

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

/// A comparison in the data's layout; with `daily`, each controller's
/// energy split over two days.
fn comparison(data: &Path, name: &str, controllers: &[(&str, f64, f64)], daily: bool) {
    let dir = data.join("comparisons").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let mut days = "controller,day,energy_kwh\n".to_owned();
    for &(controller, energy, violation) in controllers {
        std::fs::write(dir.join(format!("{controller}.json")), summary(controller, energy, violation)).unwrap();
        days += &format!("{controller},2017-01-01,{}\n{controller},2017-01-02,{}\n", energy / 2.0, energy / 2.0);
    }
    if daily {
        std::fs::write(dir.join("daily.csv"), days).unwrap();
    }
}

const RANKING_HEADER: &str = "rank,run,episodes,january_kwh,july_kwh,january_pmv_violation,july_pmv_violation,\
                              january_illuminance_violation,july_illuminance_violation,co2_violation,\
                              energy_vs_rule_based,outside_limits,second_outside_limits\n";

/// A data folder with Chicago January only: rule-based 2000 kWh, setback
/// 1800, two seeds of each agent (BDQ 1500 and 1700, DDQN-HVAC 1600 twice),
/// the chosen agents BDQ 1620 and DDQN-HVAC 1800, a held-out case and an
/// ablation row.
fn data_folder(data: &Path) {
    comparison(
        data,
        "main-chicago-january",
        &[("rule-based", 2000.0, 0.04), ("setback", 1800.0, 0.06), ("ddqn-hvac", 1800.0, 0.05), ("bdq", 1620.0, 0.06)],
        true,
    );
    comparison(
        data,
        "heldout-chicago-january",
        &[("rule-based", 2100.0, 0.04), ("setback", 1900.0, 0.0), ("ddqn-hvac", 1900.0, 0.05), ("bdq", 1995.0, 0.06)],
        false,
    );
    comparison(data, "ablation-h-january", &[("rule-based", 2000.0, 0.04), ("bdq", 1900.0, 0.05)], false);
    let training = data.join("training");
    std::fs::create_dir_all(&training).unwrap();
    for city in CITIES {
        for agent in AGENTS {
            for (seed, suffix) in [(0, ""), (1, "-seed1")] {
                let reward = if agent == "bdq" { -900 - seed } else { -950 };
                std::fs::write(
                    training.join(format!("{city}-{agent}{suffix}.csv")),
                    format!(
                        "episode,weather,period,total_reward,energy_kwh,wall_s\n0,\"Chicago, varied\",January,{reward},2500,10\n\
                         1,\"Chicago, varied\",July,-400,1500,12\n"
                    ),
                )
                .unwrap();
            }
        }
    }
    // Not a main run: left out of the training table.
    std::fs::write(training.join("settings-x-chicago.csv"), "episode,period,total_reward,energy_kwh,wall_s\n").unwrap();
    let selection = data.join("selection");
    std::fs::create_dir_all(&selection).unwrap();
    let mut ranking = RANKING_HEADER.to_owned();
    for rank in 1..=3 {
        let second = ["0", "0.013", ""][rank - 1];
        let outside = if rank == 3 { "0.02" } else { "0" };
        ranking += &format!(
            "{rank},chicago-bdq,{},1500,600,0.02,0.01,0.0,0.01,0,0.7{rank},{outside},{second}\n",
            84 - 4 * rank
        );
    }
    std::fs::write(selection.join("chicago-bdq-ranking.csv"), ranking).unwrap();
    let mut seeds = "city,agent,run,seed,episodes,period,energy_kwh,hvac_kwh,lights_kwh,pmv_violation,\
                     illuminance_violation,co2_violation\n"
        .to_owned();
    for (agent, seed, energy, pmv) in
        [("bdq", 0, 1500, 0.01), ("bdq", 1, 1700, 0.09), ("ddqn-hvac", 0, 1600, 0.02), ("ddqn-hvac", 1, 1600, 0.03)]
    {
        let run = if seed == 0 { format!("chicago-{agent}") } else { format!("chicago-{agent}-seed{seed}") };
        seeds += &format!("chicago,{agent},{run},{seed},80,january,{energy},{},200,{pmv},0,0\n", energy - 200);
    }
    // Another setting's runs, which the main table leaves out.
    seeds += "chicago,bdq,retrained-chicago-bdq,0,80,january,1,1,0,0,0,0\n";
    std::fs::write(data.join("seeds.csv"), seeds).unwrap();
}

#[test]
fn the_data_folder_reads_back_savings_days_episodes_and_rankings() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    let data = read_data(scratch.path()).unwrap();
    assert_eq!((data.main.len(), data.held_out.len(), data.ablation.len(), data.rho.len()), (1, 1, 1, 0));
    let main = &data.main[0];
    assert_eq!(
        main.controllers.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        ["rule-based", "setback", "ddqn-hvac", "bdq"]
    );
    assert!((main.saved("bdq", "rule-based").unwrap() - 0.19).abs() < 1e-12);
    assert!((main.saved("bdq", "ddqn-hvac").unwrap() - 0.1).abs() < 1e-12);
    assert_eq!(
        main.get("bdq").unwrap().daily_kwh,
        [("2017-01-01".to_owned(), 810.0), ("2017-01-02".to_owned(), 810.0)]
    );
    let chicago_bdq = &data.training[&("chicago".to_owned(), "bdq".to_owned())];
    assert_eq!(chicago_bdq.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["chicago-bdq", "chicago-bdq-seed1"]);
    assert_eq!(
        chicago_bdq[0].episodes[1],
        Episode { episode: 1, period: "July".into(), total_reward: -400.0, energy_kwh: 1500.0, wall_s: 12.0 }
    );
    assert_eq!(data.selection[&("chicago".to_owned(), "bdq".to_owned())][1].second_outside_limits, Some(0.013));
    assert_eq!(data.seeds.len(), 5);
}

/// Guards the report's own error type: each error names its file, and
/// keeps what went wrong underneath as its source, so that the command's
/// chain reads as it did when these were `anyhow` contexts.
#[test]
fn errors_name_the_file_and_keep_their_cause() {
    let scratch = tempfile::tempdir().unwrap();
    let missing = read_data(&scratch.path().join("nowhere")).unwrap_err();
    assert!(matches!(&missing, Error::Read { source, .. } if source.kind() == std::io::ErrorKind::NotFound));
    assert_eq!(missing.to_string(), format!("cannot read {}", scratch.path().join("nowhere/training").display()));

    data_folder(scratch.path());
    let summary = scratch.path().join("comparisons/main-chicago-january/bdq.json");
    std::fs::write(&summary, "{ not json").unwrap();
    let broken = read_data(scratch.path()).unwrap_err();
    assert_eq!(broken.to_string(), format!("{}: not a run summary", summary.display()));
    assert!(std::error::Error::source(&broken).is_some_and(|cause| cause.is::<serde_json::Error>()));

    let unnamed = readme(&Data::default(), "{{nothing").unwrap_err();
    assert!(matches!(unnamed, Error::Invalid(_)), "{unnamed:?}");
}

#[test]
fn the_template_gets_every_block_and_keeps_its_prose() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    let data = read_data(scratch.path()).unwrap();
    let template: String = std::iter::once("# Results\n\nProse stays.\n".to_owned())
        .chain(BLOCKS.iter().map(|(name, _)| format!("\n## {name}\n\n{{{{{name}}}}}\n")))
        .collect();
    let text = readme(&data, &template).unwrap();
    assert!(text.starts_with("# Results\n\nProse stays.\n"));
    assert!(!text.contains("{{"), "{text}");
    // The chosen agents' table and the paper's rows.
    assert!(text.contains("| Chicago January | +19.0 % | +10.0 % | +10.0 % | +2.0 points |"), "{text}");
    assert!(text.contains("*paper's rule-based* | -0.28 | 3.1 % | 583 |"), "{text}");
    assert!(text.contains("| *paper, average* | +14.3 % | +8.1 % |"), "{text}");
    // The paper never ran the held-out weather: its rows are beside the main table's only.
    assert_eq!(text.matches("| *paper, average* |").count(), 1, "{text}");
    // A sweep setting's months side by side.
    assert!(text.contains("| row | January kWh | saved vs rule-based | PMV / lux / CO2 viol. |"), "{text}");
    assert!(text.contains("| h | 1900 | +5.0 % | 5.0 / "), "{text}");
    // Over seeds: BDQ's mean 1600 against rule-based's 2000, the setback's
    // 1800 and DDQN-HVAC's 1600; the choice's savings beside them.
    let row = text.lines().find(|l| l.starts_with("| Chicago January | 2, 2 |")).expect("a seeds row");
    assert!(row.contains("| 2000 | 1800 | 1600 | 1600 | +20.0 % ["), "{row}");
    assert!(row.contains("| +11.1 % ["), "{row}");
    assert!(row.ends_with("| 0.50 [0.00, 1.00] | +19.0 % | +10.0 % | +10.0 % |"), "{row}");
    // BDQ seed 1 misses the 7 % PMV limit; within the limits BDQ saves 1 − 1500/1600.
    assert!(
        text.contains("| Chicago January | 7.0 % | 1 of 2 | 2 of 2 | 5.0 / 0.0 / 0.0 % | 2.5 / 0.0 / 0.0 % | +6.2 % ["),
        "{text}"
    );
    assert!(
        text.contains(
            "energy **missed** (+0.0 % against the 8 % asked, lower bound not above 0); comfort kept in every case"
        ),
        "{text}"
    );
    assert!(text.contains("\n## seeds-per-case\n\n2\n"), "{text}");
    assert!(text.contains("\n## last-vs-ddqn-hvac\n\n+0.0 % ["), "{text}");
    assert!(text.contains("\n## last-vs-rule-based\n\n+20.0 % ["), "{text}");
    assert!(text.contains("\n## last-improvement\n\n0.50 [0.00, 1.00]\n"), "{text}");
    assert!(
        text.contains("| chicago | bdq | 3 (1) | 2 | 1 | chicago-bdq at 80 episodes | 0.7100 | 2.0 % / 1.0 % |"),
        "{text}"
    );
    assert!(text.contains("| chicago | bdq | 2 | 2 | 22 s |"), "{text}");
    assert!(!text.contains("settings-x"), "not a main run: {text}");
}

#[test]
fn an_unknown_or_unclosed_block_is_named() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    let data = read_data(scratch.path()).unwrap();
    let error = format!("{:#}", readme(&data, "text {{main-tabel}} more").unwrap_err());
    assert!(error.contains("no block {{main-tabel}}; the blocks are seeds-table, last-vs-rule-based"), "{error}");
    let error = format!("{:#}", readme(&data, "text {{main-table").unwrap_err());
    assert!(error.contains("an unclosed {{"), "{error}");
}

#[test]
fn the_figures_are_pngs() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    let data = read_data(scratch.path()).unwrap();
    let out = scratch.path().join("results");
    std::fs::create_dir_all(&out).unwrap();
    let figures = draw_figures(&data, &out).unwrap();
    let names: Vec<&str> = figures.iter().map(|f| f.file_name().unwrap().to_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "convergence-chicago.png",
            "convergence-merced.png",
            "seeds.png",
            "daily-energy-main-chicago-january.png",
            "ablation.png"
        ]
    );
    for figure in &figures {
        let bytes = std::fs::read(figure).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", figure.display());
    }
}

/// Guards the daily figure: a main case without its daily energy is an
/// error that names the controller.
#[test]
fn a_main_case_without_daily_energy_is_named() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    std::fs::remove_file(scratch.path().join("comparisons/main-chicago-january/daily.csv")).unwrap();
    let error = format!("{:#}", read_data(scratch.path()).unwrap_err());
    assert!(error.contains("rule-based has no daily energy in daily.csv"), "{error}");
}

/// Guards the report on a fresh machine: what it reads is the committed
/// `results/data`, in the layout `scripts/experiments.sh report` writes,
/// with every main case, seed row and ranking the README's tables need.
#[test]
fn the_committed_data_reads() {
    let data =
        read_data(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../energyplus_models/octopus_office/results/data"))
            .unwrap();
    assert_eq!(data.main.len(), 4);
    assert_eq!(data.held_out.len(), 4);
    assert_eq!(data.selection.len(), 4);
    for comparison in &data.main {
        assert_eq!(comparison.controllers.len(), 4, "{}", comparison.name);
        for run in &comparison.controllers {
            assert!((28..=31).contains(&run.daily_kwh.len()), "{} {}", comparison.name, run.name);
        }
    }
    let cases = seeds::cases(&data.seeds, &data.main).unwrap();
    assert!(cases.iter().all(|c| c.bdq.len() >= 8 && c.ddqn.len() >= 8), "eight seeds or more per agent and case");
    for runs in data.training.values() {
        assert!(runs.iter().all(|r| r.episodes.len() >= 80), "80 episodes or more per main run");
    }
}

/// The project's estimators against rliable's on the committed seeds
/// (`scripts/check-stats.sh` writes `rliable.csv` from the same data): the
/// same point estimates, and intervals within what two bootstraps of
/// different random draws differ by, for every number of the seeds table:
/// the savings against rule-based, the setback and DDQN-HVAC (both agents
/// resampled) per case and over cases, the IQMs and P(improvement). The
/// tolerance is tight enough that 90 % intervals, or a bootstrap that left
/// DDQN-HVAC's seeds alone, fail it.
#[test]
fn the_estimators_agree_with_rliable_on_the_committed_seeds() {
    use crate::stats::{
        interquartile_saving, mean_saving_over_cases, probability_of_improvement, stratified_bootstrap, BOOTSTRAP_REPS,
        BOOTSTRAP_SEED,
    };
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../energyplus_models/octopus_office/results/data");
    let data = read_data(&folder).unwrap();
    let cases = seeds::cases(&data.seeds, &data.main).unwrap();
    #[derive(Deserialize)]
    struct Row {
        statistic: String,
        agent: String,
        point: f64,
        low: f64,
        high: f64,
    }
    let rows: Vec<Row> =
        csv::Reader::from_path(folder.join("rliable.csv")).unwrap().deserialize().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 20);
    let every: Vec<&seeds::CaseSeeds> = cases.iter().collect();
    for row in rows {
        let what = |ours: &crate::stats::Interval| {
            format!(
                "{} of {}: ours {ours:?}, rliable {} [{}, {}]",
                row.statistic, row.agent, row.point, row.low, row.high
            )
        };
        let baseline = |name: &str| match name {
            "saving_vs_rule_based" => seeds::Baseline::RuleBased,
            "saving_vs_setback" => seeds::Baseline::Setback,
            "saving_vs_ddqn_hvac" => seeds::Baseline::DdqnHvac,
            other => panic!("{other}"),
        };
        let through_seeds = match row.statistic.split_once('@') {
            Some((name, case)) => {
                let (city, period) = case.split_once('-').unwrap();
                let label = format!("{} {}", seeds::capitalised(city), seeds::capitalised(period));
                let case = cases.iter().find(|c| c.label == label).unwrap_or_else(|| panic!("no case {label}"));
                Some(seeds::saving(&[case], baseline(name), |_| true).unwrap())
            }
            None => match row.statistic.as_str() {
                "mean_saving_vs_setback" => seeds::saving(&every, seeds::Baseline::Setback, |_| true),
                "iqm_saving_vs_setback" => Some(seeds::interquartile(&every, seeds::Baseline::Setback)),
                "mean_saving_vs_ddqn_hvac" => seeds::saving(&every, seeds::Baseline::DdqnHvac, |_| true),
                _ => None,
            },
        };
        if let Some(ours) = through_seeds {
            assert!((ours.point - row.point).abs() < 1e-6, "{}", what(&ours));
            assert!((ours.low - row.low).abs() < SAVING_TOLERANCE, "{}", what(&ours));
            assert!((ours.high - row.high).abs() < SAVING_TOLERANCE, "{}", what(&ours));
            continue;
        }
        let strata: Vec<Vec<f64>> = if row.statistic == "probability_of_improvement" {
            cases
                .iter()
                .flat_map(|c| {
                    [c.bdq.iter().map(|r| r.energy_kwh).collect(), c.ddqn.iter().map(|r| r.energy_kwh).collect()]
                })
                .collect()
        } else {
            cases
                .iter()
                .flat_map(|c| {
                    let seeds = if row.agent == "bdq" { &c.bdq } else { &c.ddqn };
                    [seeds.iter().map(|r| r.energy_kwh).collect(), vec![c.rule_based.energy_kwh]]
                })
                .collect()
        };
        let statistic: fn(&[Vec<f64>]) -> f64 = match row.statistic.as_str() {
            "mean_saving_vs_rule_based" => mean_saving_over_cases,
            "iqm_saving_vs_rule_based" => interquartile_saving,
            "probability_of_improvement" => probability_of_improvement,
            other => panic!("{other}"),
        };
        let borrowed: Vec<&[f64]> = strata.iter().map(Vec::as_slice).collect();
        let ours = stratified_bootstrap(&borrowed, statistic, BOOTSTRAP_REPS, BOOTSTRAP_SEED);
        assert!((ours.point - row.point).abs() < 1e-6, "{}", what(&ours));
        // A probability over 8 seeds per case moves in steps of 1/256.
        let tolerance = if row.statistic == "probability_of_improvement" { 0.008 } else { SAVING_TOLERANCE };
        assert!((ours.low - row.low).abs() < tolerance && (ours.high - row.high).abs() < tolerance, "{}", what(&ours));
    }
}

/// How far a 95 % bound of ours may lie from rliable's: two bootstraps of
/// 10,000 and 50,000 resamples differ by a few 1e-4 here; 90 % bounds lie
/// about 0.3 points (0.003) inside.
const SAVING_TOLERANCE: f64 = 0.0015;

#[test]
fn a_marked_region_gets_its_block_and_the_rest_stays() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    let data = read_data(scratch.path()).unwrap();
    let document = "# Octopus\n\n<!-- report: seeds-per-case -->\nstale\nlines\n<!-- /report -->\n\nAfter.\n";
    assert_eq!(
        update_regions(&data, document).unwrap(),
        "# Octopus\n\n<!-- report: seeds-per-case -->\n2\n<!-- /report -->\n\nAfter.\n"
    );
    let error = format!("{:#}", update_regions(&data, "<!-- report: target -->\nnever closed\n").unwrap_err());
    assert!(error.contains("the region target has no <!-- /report -->"), "{error}");
}

/// Guards the report against drift: the committed results README, the
/// top-level README's result at a glance and the January question's page
/// are what `octopus report` writes from the committed data and template
/// (`scripts/experiments.sh report` re-makes them).
#[test]
fn the_committed_readmes_are_what_report_writes_from_the_committed_data() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let results = root.join("energyplus_models/octopus_office/results");
    let data = read_data(&results.join("data")).unwrap();
    let template = std::fs::read_to_string(results.join("README.template.md")).unwrap();
    let committed = std::fs::read_to_string(results.join("README.md")).unwrap();
    let written = readme(&data, &template).unwrap();
    assert!(written == committed, "results/README.md differs from report's output: run scripts/experiments.sh report");
    assert!(written.lines().count() <= 250, "the results README has {} lines", written.lines().count());
    let top = std::fs::read_to_string(root.join("README.md")).unwrap();
    assert!(update_regions(&data, &top).unwrap() == top, "README.md's result at a glance is not the committed data's");
    assert!(top.contains("<!-- report: seeds-table -->"), "README.md shows the main table over seeds");
    let january = std::fs::read_to_string(results.join("january.md")).unwrap();
    assert!(update_regions(&data, &january).unwrap() == january, "january.md's tables are not the committed data's");
    for block in ["energy-breakdown", "branch-swap", "budget-table", "budget-verdict"] {
        assert!(january.contains(&format!("<!-- report: {block} -->")), "january.md shows {block}");
    }
    let kpis = std::fs::read_to_string(results.join("kpis.md")).unwrap();
    assert!(update_regions(&data, &kpis).unwrap() == kpis, "kpis.md's table is not the committed data's");
    let rows = kpis.lines().filter(|line| line.starts_with("| Chicago") || line.starts_with("| Merced")).count();
    assert_eq!(rows, 16, "kpis.md has the KPIs of the main table's four controllers in four cases");
}

#[test]
fn the_kpi_table_has_a_row_for_each_run_whose_summary_has_kpis() {
    let scratch = tempfile::tempdir().unwrap();
    data_folder(scratch.path());
    let path = scratch.path().join("comparisons/main-chicago-january/bdq.json");
    let mut bdq: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    bdq["kpis"] = serde_json::json!({
        "tdis_kh": 12.34, "idis_ppmh": 5.6, "ener_kwh_m2": 16.2, "cost_per_m2": 3.24,
        "emis_kg_m2": 8.1, "pele_kw_m2": 0.0312, "time_rat": 0.00012
    });
    std::fs::write(&path, bdq.to_string()).unwrap();
    let table = readme(&read_data(scratch.path()).unwrap(), "{{kpi-table}}").unwrap();
    let rows: Vec<&str> = table.lines().filter(|line| line.starts_with("| Chicago")).collect();
    assert_eq!(rows, ["| Chicago January | bdq | 12.3 | 6 | 16.20 | 3.24 | 8.10 | 0.0312 | 1.2e-4 |"], "{table}");
}
