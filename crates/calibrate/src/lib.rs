//! Calibration as the OCTOPUS paper does it: an N-factorial design over a
//! few model parameters, each grid point simulated, and the points ranked by
//! how close they come to a target.
//!
//! Two kinds of target:
//! - **measured data**, judged by ASHRAE Guideline 14: NMBE and CV(RMSE) of
//!   hourly zone temperature (limits 10 % and 30 %) and of monthly energy
//!   (5 % and 15 %);
//! - **summary statistics** of a controller's run (PMV mean and violation,
//!   illuminance, CO2, energy), each with a tolerance.
//!
//! This crate plans the grid, edits the IDF text and scores; it runs
//! nothing. The `octopus calibrate` command runs the grid on EnergyPlus.

use std::fmt::Write as _;

pub use octopus_idf::FieldRef;

/// One parameter of the design: a field of one or more objects, and the
/// candidate values.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// For tables (`winter clothing`).
    pub name: String,
    /// The IDF object type (`Material`).
    pub class: String,
    /// The objects whose fields take the value (all of them, together).
    pub objects: Vec<String>,
    /// The fields of each object that take the value (a seasonal schedule's
    /// winter months, say).
    pub fields: Vec<FieldRef>,
    /// Candidate values, as IDF text.
    pub values: Vec<String>,
}

/// One grid point: an index into each parameter's values.
pub type Point = Vec<usize>;

/// Every combination of the parameters' values (the full factorial), the
/// first parameter varying slowest.
pub fn grid(parameters: &[Parameter]) -> Vec<Point> {
    parameters.iter().fold(vec![vec![]], |points, parameter| {
        points
            .into_iter()
            .flat_map(|point| {
                (0..parameter.values.len()).map(move |value| {
                    let mut next = point.clone();
                    next.push(value);
                    next
                })
            })
            .collect()
    })
}

/// The model text at `point`. `idd` resolves field names.
pub fn apply(
    text: &str,
    parameters: &[Parameter],
    point: &[usize],
    idd: Option<&str>,
) -> Result<String, CalibrateError> {
    let mut text = text.to_owned();
    for (parameter, &value) in parameters.iter().zip(point) {
        let error = |source| CalibrateError::Parameter { name: parameter.name.clone(), source };
        for field in &parameter.fields {
            let index = octopus_idf::field_index(field, &parameter.class, idd).map_err(error)?;
            for object in &parameter.objects {
                text = octopus_idf::with_field(&text, &parameter.class, object, index, &parameter.values[value])
                    .map_err(error)?;
            }
        }
    }
    Ok(text)
}

/// A calibration that cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrateError {
    #[error("parameter {name:?}")]
    Parameter { name: String, source: octopus_idf::IdfError },
    #[error("the measured and simulated series do not line up: {0}")]
    Mismatch(String),
}

/// ASHRAE Guideline 14 statistics of simulated against measured values, in
/// percent: NMBE = Σ(m − s) / ((n − p)·m̄), CV(RMSE) = √(Σ(m − s)² / (n − p)) / m̄,
/// with p = 1 as the Guideline uses for calibrated simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub nmbe: f64,
    pub cvrmse: f64,
    pub n: usize,
}

/// The Guideline's limits for calibrated simulation, in percent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub nmbe: f64,
    pub cvrmse: f64,
}

pub const HOURLY_LIMITS: Limits = Limits { nmbe: 10.0, cvrmse: 30.0 };
pub const MONTHLY_LIMITS: Limits = Limits { nmbe: 5.0, cvrmse: 15.0 };

/// The fit of `simulated` to `measured` (same length, same order); None
/// with fewer than two values or a zero measured mean.
pub fn fit(measured: &[f64], simulated: &[f64]) -> Result<Option<Fit>, CalibrateError> {
    if measured.len() != simulated.len() {
        return Err(CalibrateError::Mismatch(format!(
            "{} measured values, {} simulated",
            measured.len(),
            simulated.len()
        )));
    }
    let n = measured.len();
    if n < 2 {
        return Ok(None);
    }
    let mean = measured.iter().sum::<f64>() / n as f64;
    if mean == 0.0 {
        return Ok(None);
    }
    let dof = (n - 1) as f64;
    let bias: f64 = measured.iter().zip(simulated).map(|(m, s)| m - s).sum();
    let squares: f64 = measured.iter().zip(simulated).map(|(m, s)| (m - s).powi(2)).sum();
    Ok(Some(Fit { nmbe: 100.0 * bias / (dof * mean), cvrmse: 100.0 * (squares / dof).sqrt() / mean, n }))
}

impl Fit {
    /// The larger of |NMBE| and CV(RMSE), each over its limit: ≤ 1 meets the Guideline.
    pub fn ratio(&self, limits: Limits) -> f64 {
        (self.nmbe.abs() / limits.nmbe).max(self.cvrmse / limits.cvrmse)
    }
}

/// A summary statistic to calibrate to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// Within `tolerance` of `value`.
    Near { value: f64, tolerance: f64 },
    /// Within `[min, max]`.
    Within { min: f64, max: f64 },
}

impl Target {
    /// The distance from the target over its allowance: ≤ 1 meets it (for
    /// a range, the distance from its middle over half its width).
    pub fn ratio(&self, simulated: f64) -> f64 {
        match *self {
            Target::Near { value, tolerance } => (simulated - value).abs() / tolerance,
            Target::Within { min, max } => (simulated - (min + max) / 2.0).abs() / ((max - min) / 2.0),
        }
    }
}

/// How one grid point did: one ratio per criterion (≤ 1 meets it).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Score {
    /// (criterion, simulated value, ratio to its tolerance or limit)
    pub criteria: Vec<(String, f64, f64)>,
    /// Criteria that are aims, not musts: they add to the distance but a
    /// miss is not counted.
    pub aims: Vec<String>,
    /// Steps the rule book answered because the point's controller (an
    /// agent) failed: a point scored partly on the fallback's actions.
    pub fallback_steps: u64,
}

/// A criterion's ratio to its tolerance is met at 1 or below; NaN is not.
fn within(ratio: f64) -> bool {
    ratio <= 1.0
}

impl Score {
    /// Must criteria missed (a NaN ratio, from a failed statistic, is a miss).
    pub fn misses(&self) -> usize {
        self.criteria.iter().filter(|(name, _, ratio)| !within(*ratio) && !self.aims.contains(name)).count()
    }

    /// Σ ratio²: how far off the point is overall.
    pub fn distance(&self) -> f64 {
        self.criteria.iter().map(|(_, _, ratio)| ratio * ratio).sum()
    }
}

/// One grid point's result: its score, or why it failed.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub point: Point,
    pub result: Result<Score, String>,
}

/// The outcomes best first: fewest criteria missed, then the smallest
/// distance; failed points last, in grid order.
pub fn rank(mut outcomes: Vec<Outcome>) -> Vec<Outcome> {
    outcomes.sort_by(|a, b| match (&a.result, &b.result) {
        (Ok(x), Ok(y)) => x.misses().cmp(&y.misses()).then(x.distance().total_cmp(&y.distance())),
        (Ok(_), Err(_)) => std::cmp::Ordering::Less,
        (Err(_), Ok(_)) => std::cmp::Ordering::Greater,
        (Err(_), Err(_)) => a.point.cmp(&b.point),
    });
    outcomes
}

/// The criteria's names, from the first scored outcome.
fn criteria_names(ranked: &[Outcome]) -> Vec<String> {
    ranked
        .iter()
        .find_map(|o| o.result.as_ref().ok())
        .map(|s| s.criteria.iter().map(|(name, _, _)| name.clone()).collect())
        .unwrap_or_default()
}

/// The ranked table as CSV: rank, each parameter's value, each criterion's
/// simulated value and ratio, misses, distance, fallback steps, error.
pub fn table_csv(parameters: &[Parameter], ranked: &[Outcome]) -> String {
    let quote = |text: &str| format!("\"{}\"", text.replace('"', "\"\""));
    let criteria = criteria_names(ranked);
    let mut header = vec!["rank".to_owned()];
    header.extend(parameters.iter().map(|p| quote(&p.name)));
    for name in &criteria {
        header.push(quote(name));
        header.push(quote(&format!("{name} ratio")));
    }
    header.extend(["misses", "distance", "fallback_steps", "error"].map(str::to_owned));
    let mut text = header.join(",") + "\n";
    for (rank, outcome) in ranked.iter().enumerate() {
        let mut row = vec![(rank + 1).to_string()];
        row.extend(parameters.iter().zip(&outcome.point).map(|(p, &v)| quote(&p.values[v])));
        match &outcome.result {
            Ok(score) => {
                for (_, value, ratio) in &score.criteria {
                    row.push(format!("{value}"));
                    row.push(format!("{ratio}"));
                }
                row.extend([
                    score.misses().to_string(),
                    format!("{}", score.distance()),
                    score.fallback_steps.to_string(),
                    String::new(),
                ]);
            }
            Err(error) => {
                row.extend(std::iter::repeat_n(String::new(), 2 * criteria.len() + 3));
                // One line a point, whatever EnergyPlus quoted.
                row.push(quote(&error.split_whitespace().collect::<Vec<_>>().join(" ")));
            }
        }
        text.push_str(&(row.join(",") + "\n"));
    }
    text
}

/// The ranked table as Markdown, each criterion's simulated value with its
/// ratio (✓ where it meets its tolerance or limit).
pub fn table_markdown(parameters: &[Parameter], ranked: &[Outcome]) -> String {
    let criteria = criteria_names(ranked);
    let mut text = String::from("| rank |");
    for name in parameters.iter().map(|p| &p.name).chain(&criteria) {
        let _ = write!(text, " {name} |");
    }
    text.push_str(" misses |\n|---|");
    text.push_str(&"---|".repeat(parameters.len() + criteria.len() + 1));
    text.push('\n');
    for (rank, outcome) in ranked.iter().enumerate() {
        let _ = write!(text, "| {} |", rank + 1);
        for (parameter, &value) in parameters.iter().zip(&outcome.point) {
            let _ = write!(text, " {} |", parameter.values[value]);
        }
        match &outcome.result {
            Ok(score) => {
                for (_, value, ratio) in &score.criteria {
                    let mark = if *ratio <= 1.0 { " ✓" } else { "" };
                    let _ = write!(text, " {} ({ratio:.2}){mark} |", significant(*value));
                }
                let fallback = match score.fallback_steps {
                    0 => String::new(),
                    steps => format!(" ({steps} steps by the rule book)"),
                };
                let _ = writeln!(text, " {}{fallback} |", score.misses());
            }
            Err(error) => {
                let error = error.split_whitespace().collect::<Vec<_>>().join(" ").replace('|', "/");
                let _ = writeln!(text, " failed: {error} |{}", " |".repeat(criteria.len()));
            }
        }
    }
    text
}

/// A value with as many decimals as its size calls for.
fn significant(value: f64) -> String {
    match value.abs() {
        v if v >= 100.0 => format!("{value:.0}"),
        v if v >= 10.0 => format!("{value:.1}"),
        _ => format!("{value:.3}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parameter(name: &str, values: &[&str]) -> Parameter {
        Parameter {
            name: name.into(),
            class: "Material".into(),
            objects: vec!["Insulation".into()],
            fields: vec![FieldRef::Position(3)],
            values: values.iter().map(|v| (*v).to_owned()).collect(),
        }
    }

    #[test]
    fn the_grid_is_the_full_factorial() {
        let parameters = [parameter("a", &["1", "2"]), parameter("b", &["x", "y", "z"])];
        let points = grid(&parameters);
        assert_eq!(points, [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]);
        assert_eq!(grid(&[]), [Vec::<usize>::new()], "no parameter: the model itself");
    }

    #[test]
    fn a_point_sets_each_field_of_each_object() {
        let text = "Material, Insulation, Rough, 0.08, 0.04;\nMaterial, Brick, Rough, 0.1, 0.89;\n";
        let mut both = parameter("thickness", &["0.08", "0.16"]);
        both.objects.push("Brick".into());
        let copy = apply(text, &[both], &[1], None).unwrap();
        let objects = octopus_idf::objects(&copy).unwrap();
        assert_eq!(objects[0].fields[2], "0.16");
        assert_eq!(objects[1].fields[2], "0.16");
        let mut missing = parameter("thickness", &["1"]);
        missing.objects = vec!["Insulaton".into()];
        let error = apply(text, &[missing], &[0], None).unwrap_err();
        assert!(matches!(error, CalibrateError::Parameter { ref name, .. } if name == "thickness"), "{error:?}");
    }

    #[test]
    fn guideline_14_statistics_by_hand() {
        // m = 10, 20, 30 (mean 20); s = 12, 18, 33: m − s = −2, 2, −3.
        let fit = fit(&[10.0, 20.0, 30.0], &[12.0, 18.0, 33.0]).unwrap().unwrap();
        assert!((fit.nmbe - 100.0 * -3.0 / (2.0 * 20.0)).abs() < 1e-12, "{}", fit.nmbe);
        assert!((fit.cvrmse - 100.0 * (17.0f64 / 2.0).sqrt() / 20.0).abs() < 1e-12, "{}", fit.cvrmse);
        // |NMBE| = 7.5 % is over the monthly 5 % while CV(RMSE) = 14.6 % is under 15 %.
        assert!((fit.ratio(MONTHLY_LIMITS) - 1.5).abs() < 1e-12, "{}", fit.ratio(MONTHLY_LIMITS));
        assert_eq!(super::fit(&[5.0], &[5.0]).unwrap(), None, "one month is no monthly statistic");
        assert!(super::fit(&[1.0, 2.0], &[1.0]).is_err());
    }

    #[test]
    fn targets_and_aims() {
        let near = Target::Near { value: -0.28, tolerance: 0.25 };
        assert!((near.ratio(-0.38) - 0.4).abs() < 1e-12);
        let within = Target::Within { min: 500.0, max: 700.0 };
        let cases = [(600.0, 0.0), (500.0, 1.0), (450.0, 1.5), (700.0, 1.0)];
        for (simulated, ratio) in cases {
            assert!((within.ratio(simulated) - ratio).abs() < 1e-12, "{simulated}");
        }
        let score = Score {
            criteria: vec![("PMV".into(), 0.0, 0.5), ("energy".into(), 0.0, 2.0), ("lux".into(), 0.0, f64::NAN)],
            aims: vec!["energy".into()],
            fallback_steps: 0,
        };
        assert_eq!(score.misses(), 1, "the aim's miss is not counted; the NaN is");
    }

    #[test]
    fn ranking_puts_fewest_misses_first_and_failures_last() {
        let score = |ratios: &[f64]| {
            Ok(Score { criteria: ratios.iter().map(|&r| ("c".into(), 0.0, r)).collect(), ..Score::default() })
        };
        let outcomes = vec![
            Outcome { point: vec![0], result: Err("EnergyPlus failed".into()) },
            Outcome { point: vec![1], result: score(&[0.2, 1.5]) },
            Outcome { point: vec![2], result: score(&[0.9, 0.9]) },
            Outcome { point: vec![3], result: score(&[0.1, 0.5]) },
            Outcome { point: vec![4], result: score(&[f64::NAN, 0.1]) },
        ];
        let order: Vec<usize> = rank(outcomes).iter().map(|o| o.point[0]).collect();
        assert_eq!(order, [3, 2, 1, 4, 0]);
    }

    #[test]
    fn tables_show_values_ratios_and_failures() {
        let parameters = [parameter("clothing", &["0.5", "1.0"])];
        let ranked = vec![
            Outcome {
                point: vec![1],
                result: Ok(Score { criteria: vec![("PMV mean".into(), -0.31, 0.12)], aims: vec![], fallback_steps: 3 }),
            },
            Outcome { point: vec![0], result: Err("EnergyPlus:\n   ** Fatal ** x".into()) },
        ];
        let markdown = table_markdown(&parameters, &ranked);
        assert!(markdown.contains("| 1 | 1.0 | -0.310 (0.12) ✓ | 0 (3 steps by the rule book) |"), "{markdown}");
        assert!(markdown.contains("| 2 | 0.5 | failed: EnergyPlus: ** Fatal ** x |"), "{markdown}");
        let csv = table_csv(&parameters, &ranked);
        assert_eq!(
            csv.lines().next().unwrap(),
            "rank,\"clothing\",\"PMV mean\",\"PMV mean ratio\",misses,distance,fallback_steps,error"
        );
        assert_eq!(csv.lines().nth(1).unwrap(), "1,\"1.0\",-0.31,0.12,0,0.0144,3,");
        assert_eq!(csv.lines().nth(2).unwrap(), "2,\"0.5\",,,,,,\"EnergyPlus: ** Fatal ** x\"", "one line a point");
    }
}
