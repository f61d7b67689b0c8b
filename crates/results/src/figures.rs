//! The README's figures, as PNG: convergence over seeds, daily energy, the
//! seeds' points, and the sweeps' bars.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use plotters::prelude::*;

use super::{Comparison, Data, CITIES};
use crate::stats::{mean, stratified_bootstrap};

/// Draws every figure; returns their paths.
pub fn draw_figures(data: &Data, out: &Path) -> Result<Vec<PathBuf>> {
    register_font()?;
    let mut figures = Vec::new();
    for city in CITIES {
        let path = out.join(format!("convergence-{city}.png"));
        convergence(data, city, &path)?;
        figures.push(path);
    }
    let path = out.join("seeds.png");
    seed_points(data, &path)?;
    figures.push(path);
    let curve = super::january::budget_curve(&data.budget);
    if !curve.is_empty() {
        let path = out.join("budget.png");
        budget(&curve, &path)?;
        figures.push(path);
    }
    for comparison in &data.main {
        let path = out.join(format!("daily-energy-{}.png", comparison.name));
        daily(comparison, &path)?;
        figures.push(path);
    }
    for (comparisons, name, title) in
        [(&data.ablation, "ablation.png", "Subsystem ablation"), (&data.rho, "rho.png", "Reward weights ρ")]
    {
        if comparisons.iter().any(|c| c.get("bdq").is_some()) {
            let path = out.join(name);
            bars(comparisons, title, &path)?;
            figures.push(path);
        }
    }
    Ok(figures)
}

/// Resamples behind a convergence band: one interval per episode and line.
const BAND_REPS: usize = 2000;

/// Total reward per training episode of `city`'s main runs: for each agent
/// and month the mean over seeds, in a band of its 95 % bootstrap interval.
fn convergence(data: &Data, city: &str, path: &Path) -> Result<()> {
    let mut lines: Vec<Band> = Vec::new();
    for ((run_city, agent), runs) in &data.training {
        if run_city != city {
            continue;
        }
        for period in ["January", "July"] {
            let mut by_episode: std::collections::BTreeMap<u64, Vec<f64>> = Default::default();
            for run in runs {
                for e in run.episodes.iter().filter(|e| e.period == period) {
                    by_episode.entry(e.episode).or_default().push(e.total_reward);
                }
            }
            let points = by_episode
                .iter()
                .map(|(&episode, rewards)| {
                    let interval = stratified_bootstrap(&[rewards], |s| mean(&s[0]), BAND_REPS, episode);
                    (episode as f64, interval.point, interval.low, interval.high)
                })
                .collect();
            lines.push(Band { label: format!("{agent} · {period} ({} seeds)", runs.len()), points, markers: false });
        }
    }
    let (x_max, y_min, y_max) = lines
        .iter()
        .flat_map(|l| l.points.iter())
        .fold((1.0f64, f64::MAX, f64::MIN), |(x, lo, hi), &(e, _, l, h)| (x.max(e), lo.min(l), hi.max(h)));
    let axes = Axes {
        title: format!(
            "Reward per training episode, {} (mean over seeds, 95 % interval)",
            super::seeds::capitalised(city)
        ),
        x: ("episode", 0.0..x_max),
        y: ("total reward", y_min..y_max.max(y_min + 1.0)),
        legend: SeriesLabelPosition::LowerRight,
    };
    band_chart(&axes, &lines, path)
}

/// BDQ's saving against DDQN-HVAC by training budget: the Januarys' and
/// the Julys' means over seeds with their 95 % bands, beside the paper's
/// one run.
fn budget(curve: &[super::january::BudgetPoint], path: &Path) -> Result<()> {
    let percent = |i: &crate::stats::Interval, x: u64| (x as f64, 100.0 * i.point, 100.0 * i.low, 100.0 * i.high);
    let flat = |y: f64| {
        vec![
            (0.0, 100.0 * y, 100.0 * y, 100.0 * y),
            (super::january::BUDGET_MAX as f64, 100.0 * y, 100.0 * y, 100.0 * y),
        ]
    };
    let [(_, _, paper_january), (_, _, paper_july), _] = super::paper::SAVINGS;
    let lines = vec![
        Band {
            label: "January mean, 4 seeds".into(),
            points: curve.iter().map(|p| percent(&p.january, p.episodes)).collect(),
            markers: true,
        },
        Band {
            label: "July mean, 4 seeds".into(),
            points: curve.iter().map(|p| percent(&p.july, p.episodes)).collect(),
            markers: true,
        },
        Band { label: "paper, January (one run)".into(), points: flat(paper_january), markers: false },
        Band { label: "paper, July (one run)".into(), points: flat(paper_july), markers: false },
    ];
    let (y_min, y_max) = lines
        .iter()
        .flat_map(|l| l.points.iter())
        .fold((0.0f64, 0.0f64), |(lo, hi), &(_, _, l, h)| (lo.min(l), hi.max(h)));
    let axes = Axes {
        title: "BDQ's energy saving against DDQN-HVAC by training budget (95 % interval over seeds)".into(),
        x: ("training episodes", 0.0..super::january::BUDGET_MAX as f64),
        y: ("saved, %", (y_min - 2.0)..(y_max + 2.0)),
        legend: SeriesLabelPosition::LowerRight,
    };
    band_chart(&axes, &lines, path)
}

/// A line with a band around it: (x, y, low, high).
struct Band {
    label: String,
    points: Vec<(f64, f64, f64, f64)>,
    /// Each point drawn with its interval as a bar, for lines of a few
    /// measured points (a band between two points says little, and one
    /// point has none).
    markers: bool,
}

fn band_chart(axes: &Axes, lines: &[Band], path: &Path) -> Result<()> {
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&axes.title, (FONT, 22))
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
    for (k, line) in lines.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let outline: Vec<(f64, f64)> = line
            .points
            .iter()
            .map(|&(x, _, _, high)| (x, high))
            .chain(line.points.iter().rev().map(|&(x, _, low, _)| (x, low)))
            .collect();
        if line.points.iter().any(|&(_, _, low, high)| high > low) {
            chart
                .draw_series(std::iter::once(Polygon::new(outline, color.mix(0.2).filled())))
                .map_err(plot_error(path))?;
        }
        chart
            .draw_series(LineSeries::new(line.points.iter().map(|&(x, y, ..)| (x, y)), color.stroke_width(2)))
            .map_err(plot_error(path))?
            .label(line.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        if line.markers {
            for &(x, y, low, high) in &line.points {
                chart
                    .draw_series(std::iter::once(PathElement::new(vec![(x, low), (x, high)], color.stroke_width(2))))
                    .map_err(plot_error(path))?;
                chart.draw_series(std::iter::once(Circle::new((x, y), 4, color.filled()))).map_err(plot_error(path))?;
            }
        }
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

/// Every seed's last agent per case as a point, its energy over
/// rule-based's (rule-based at 1), with the setback's level and the chosen
/// agents as crosses.
fn seed_points(data: &Data, path: &Path) -> Result<()> {
    let cases = super::seeds::cases(&data.seeds, &data.main)?;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error(path))?;
    let ratios: Vec<f64> = cases
        .iter()
        .flat_map(|case| {
            let rb = case.rule_based.energy_kwh;
            case.bdq
                .iter()
                .chain(&case.ddqn)
                .map(|r| r.energy_kwh / rb)
                .chain([case.setback.energy_kwh / rb])
                .collect::<Vec<_>>()
        })
        .collect();
    let (lo, hi) = ratios.iter().fold((1.0f64, 1.0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
    let mut chart = ChartBuilder::on(&root)
        .caption("Every seed's last agent: energy over rule-based's (× chosen agent, – setback)", (FONT, 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..cases.len() as f64, (lo - 0.05)..(hi + 0.05).max(1.05))
        .map_err(plot_error(path))?;
    let labels: Vec<String> = cases.iter().map(|c| c.label.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(cases.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let k = x.floor() as usize;
            if (x - k as f64 - 0.5).abs() < 0.01 {
                labels.get(k).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("energy / rule-based's")
        .label_style((FONT, 14))
        .draw()
        .map_err(plot_error(path))?;
    for (k, case) in cases.iter().enumerate() {
        let x0 = k as f64;
        let rb = case.rule_based.energy_kwh;
        let level =
            |y: f64, color: RGBColor| PathElement::new(vec![(x0 + 0.05, y), (x0 + 0.95, y)], color.stroke_width(2));
        chart
            .draw_series([level(1.0, BLACK), level(case.setback.energy_kwh / rb, PALETTE[7])])
            .map_err(plot_error(path))?;
        for (offset, rows, color) in [(0.3, &case.ddqn, PALETTE[1]), (0.7, &case.bdq, PALETTE[0])] {
            let n = rows.len().max(1) as f64;
            chart
                .draw_series(rows.iter().enumerate().map(|(i, r)| {
                    let x = x0 + offset + 0.12 * (i as f64 / n - 0.5);
                    Circle::new((x, r.energy_kwh / rb), 5, color.filled())
                }))
                .map_err(plot_error(path))?;
        }
        let chosen = data.main.iter().find(|c| c.label() == case.label);
        for (offset, agent, color) in [(0.3, "ddqn-hvac", PALETTE[1]), (0.7, "bdq", PALETTE[0])] {
            if let Some(run) = chosen.and_then(|c| c.get(agent)) {
                chart
                    .draw_series([Cross::new(
                        (x0 + offset + 0.1, run.summary.energy_kwh / rb),
                        7,
                        color.stroke_width(2),
                    )])
                    .map_err(plot_error(path))?;
            }
        }
    }
    for (label, color) in
        [("BDQ", PALETTE[0]), ("DDQN-HVAC", PALETTE[1]), ("setback", PALETTE[7]), ("rule-based", BLACK)]
    {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(plot_error(path))?
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .map_err(plot_error(path))?;
    root.present().map_err(plot_error(path))?;
    Ok(())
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
    plotters::style::register_font(FONT, FontStyle::Normal, DEJAVU).map_err(|_| Error::Font)
}

fn plot_error<E: std::fmt::Debug>(path: &Path) -> impl FnOnce(E) -> Error + '_ {
    move |error| Error::Figure { path: path.to_owned(), message: format!("{error:?}") }
}

/// A line chart's caption, axes and legend corner.
struct Axes {
    title: String,
    x: (&'static str, std::ops::Range<f64>),
    y: (&'static str, std::ops::Range<f64>),
    legend: SeriesLabelPosition,
}

/// One labelled line per series, in the palette's colours: a band chart
/// whose bands have no width.
fn line_chart(axes: &Axes, lines: &[(String, Vec<(f64, f64)>)], path: &Path) -> Result<()> {
    let lines: Vec<Band> = lines
        .iter()
        .map(|(label, points)| Band {
            label: label.clone(),
            points: points.iter().map(|&(x, y)| (x, y, y, y)).collect(),
            markers: false,
        })
        .collect();
    band_chart(axes, &lines, path)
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
