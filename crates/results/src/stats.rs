//! Interval estimates over training seeds, the estimators that Agarwal et
//! al. recommend ("Deep Reinforcement Learning at the Edge of the
//! Statistical Precipice", NeurIPS 2021) and that their `rliable` library
//! implements: percentile intervals from a stratified bootstrap, the
//! interquartile mean, and the probability of improvement.
//!
//! A *stratum* is one agent's seeds in one case (city and month). The
//! bootstrap resamples every stratum on its own, with replacement and at its
//! own size, as `rliable`'s `StratifiedIndependentBootstrap` does, so that an
//! interval over two agents carries both agents' seed-to-seed spread.
//! `scripts/check-stats.py` checks these against `rliable` on the main
//! table's seeds.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Bootstrap resamples behind every interval of the report; `rliable`'s
/// default is 50,000, and 10,000 moves a 95 % bound by well under 0.1 points
/// here while keeping `report` quick.
pub const BOOTSTRAP_REPS: usize = 10_000;

/// The resampling is seeded, so that `report` writes the same README from
/// the same data.
pub const BOOTSTRAP_SEED: u64 = 20_211_206;

/// A point estimate and its 95 % percentile interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub point: f64,
    pub low: f64,
    pub high: f64,
}

impl Interval {
    /// "+5.2 % [+1.1, +9.0]", for savings and other fractions.
    pub fn percent(&self) -> String {
        format!("{:+.1} % [{:+.1}, {:+.1}]", 100.0 * self.point, 100.0 * self.low, 100.0 * self.high)
    }

    /// "0.62 [0.48, 0.75]", for probabilities.
    pub fn plain(&self) -> String {
        format!("{:.2} [{:.2}, {:.2}]", self.point, self.low, self.high)
    }
}

/// `statistic` over `strata` with its 95 % interval: the 2.5th and 97.5th
/// percentiles (linear interpolation, numpy's default) of `statistic` over
/// `reps` stratified resamples.
///
/// Panics when a stratum is empty: a statistic over no seeds has no meaning,
/// and callers check their data before.
pub fn stratified_bootstrap<F>(strata: &[&[f64]], statistic: F, reps: usize, seed: u64) -> Interval
where
    F: Fn(&[Vec<f64>]) -> f64,
{
    assert!(strata.iter().all(|s| !s.is_empty()), "a stratum without seeds");
    let original: Vec<Vec<f64>> = strata.iter().map(|s| s.to_vec()).collect();
    let point = statistic(&original);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut resample: Vec<Vec<f64>> = original.clone();
    let mut estimates = Vec::with_capacity(reps);
    for _ in 0..reps {
        for (drawn, stratum) in resample.iter_mut().zip(strata) {
            for value in drawn.iter_mut() {
                *value = stratum[rng.random_range(0..stratum.len())];
            }
        }
        estimates.push(statistic(&resample));
    }
    estimates.sort_by(f64::total_cmp);
    Interval { point, low: percentile(&estimates, 2.5), high: percentile(&estimates, 97.5) }
}

/// numpy's `percentile` with its default linear interpolation, of sorted
/// values.
fn percentile(sorted: &[f64], q: f64) -> f64 {
    let position = q / 100.0 * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = position.ceil() as usize;
    sorted[below] + (sorted[above] - sorted[below]) * (position - below as f64)
}

pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The mean of the middle half: scipy's `trim_mean(values, 0.25)`, which
/// `rliable`'s IQM is, cutting ⌊n/4⌋ values from each end.
pub fn interquartile_mean(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    mean(&sorted[cut..sorted.len() - cut])
}

/// P(X > Y) for one seed drawn from each, ties counting one half: the
/// Mann-Whitney U statistic over m·n, as `rliable` computes it per task.
pub fn probability_greater(x: &[f64], y: &[f64]) -> f64 {
    let mut wins = 0.0;
    for a in x {
        for b in y {
            wins += if a > b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / (x.len() * y.len()) as f64
}

/// The saving of `ours` against `baseline` over cases: for each case
/// 1 − mean(ours)/mean(baseline), then the mean over cases. `strata` holds
/// each case's seeds as `[ours, baseline, ours, baseline, …]`; a baseline
/// without seeds (rule-based, setback) is a stratum of one value.
pub fn mean_saving_over_cases(strata: &[Vec<f64>]) -> f64 {
    let savings: Vec<f64> = strata.chunks(2).map(|pair| 1.0 - mean(&pair[0]) / mean(&pair[1])).collect();
    mean(&savings)
}

/// The probability of improvement over cases, each case a pair of strata
/// `[ours, baseline]` of energies: P(an `ours` seed uses less energy than a
/// `baseline` seed), averaged over cases.
pub fn probability_of_improvement(strata: &[Vec<f64>]) -> f64 {
    let per_case: Vec<f64> = strata.chunks(2).map(|pair| probability_greater(&pair[1], &pair[0])).collect();
    mean(&per_case)
}

/// The IQM over every (case, seed) of the saving against a baseline with a
/// single value per case: strata as for `mean_saving_over_cases`, the
/// baseline's stratum holding that one value.
pub fn interquartile_saving(strata: &[Vec<f64>]) -> f64 {
    let savings: Vec<f64> = strata
        .chunks(2)
        .flat_map(|pair| {
            let baseline = mean(&pair[1]);
            pair[0].iter().map(move |ours| 1.0 - ours / baseline)
        })
        .collect();
    interquartile_mean(&savings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interquartile_mean_cuts_a_quarter_from_each_end() {
        for (values, expected) in [
            (vec![1.0, 2.0, 3.0, 4.0], 2.5),
            (vec![100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -50.0], 3.5),
            // n = 5 cuts one from each end, as trim_mean(…, 0.25) does.
            (vec![0.0, 10.0, 20.0, 30.0, 1000.0], 20.0),
            (vec![7.0], 7.0),
        ] {
            assert_eq!(interquartile_mean(&values), expected, "{values:?}");
        }
    }

    #[test]
    fn probability_greater_counts_ties_as_half() {
        for (x, y, expected) in [
            (vec![2.0], vec![1.0], 1.0),
            (vec![1.0], vec![2.0], 0.0),
            (vec![1.0], vec![1.0], 0.5),
            (vec![1.0, 3.0], vec![2.0, 2.0], 0.5),
            (vec![1.0, 2.0, 3.0], vec![2.0], 0.5),
            (vec![5.0, 6.0], vec![1.0, 2.0, 5.0], (3.0 + 2.5) / 6.0 + 0.0),
        ] {
            assert!((probability_greater(&x, &y) - expected).abs() < 1e-12, "{x:?} {y:?}");
        }
    }

    #[test]
    fn improvement_means_less_energy() {
        // Case one: ours always below; case two: ours always above.
        let strata = vec![vec![90.0, 95.0], vec![100.0, 110.0], vec![60.0], vec![50.0, 55.0]];
        assert_eq!(probability_of_improvement(&strata), 0.5);
    }

    #[test]
    fn mean_saving_is_of_the_case_means_averaged_over_cases() {
        let strata = vec![vec![90.0, 70.0], vec![100.0], vec![50.0], vec![40.0, 60.0]];
        // 1 − 80/100 = 0.2, 1 − 50/50 = 0.
        assert!((mean_saving_over_cases(&strata) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn percentile_interpolates_as_numpy_does() {
        let sorted: Vec<f64> = (0..=10).map(f64::from).collect();
        for (q, expected) in [(0.0, 0.0), (2.5, 0.25), (50.0, 5.0), (97.5, 9.75), (100.0, 10.0)] {
            assert!((percentile(&sorted, q) - expected).abs() < 1e-12, "q = {q}");
        }
    }

    #[test]
    fn an_interval_over_identical_seeds_is_the_point() {
        let ours = [80.0; 8];
        let baseline = [100.0];
        let interval = stratified_bootstrap(&[&ours, &baseline], mean_saving_over_cases, 1000, 1);
        assert!(interval.low == interval.point && interval.high == interval.point, "{interval:?}");
        assert!((interval.point - 0.2).abs() < 1e-12);
    }

    #[test]
    fn the_interval_holds_the_point_and_narrows_with_more_seeds() {
        let few = [70.0, 90.0, 80.0, 100.0];
        let many: Vec<f64> = few.iter().cycle().take(64).copied().collect();
        let baseline = [100.0];
        let wide = stratified_bootstrap(&[&few, &baseline], mean_saving_over_cases, 4000, 7);
        let narrow = stratified_bootstrap(&[&many, &baseline], mean_saving_over_cases, 4000, 7);
        assert!((wide.point - 0.15).abs() < 1e-12 && (narrow.point - 0.15).abs() < 1e-12);
        assert!(wide.low < 0.15 && 0.15 < wide.high);
        // The standard error of a mean of n seeds falls as 1/√n: 4 → 64 is a quarter.
        let ratio = (narrow.high - narrow.low) / (wide.high - wide.low);
        assert!((0.15..0.4).contains(&ratio), "width ratio {ratio}");
        // Four seeds of spread σ = 11.2 kWh around 85: ±1.96·σ/√4/100 ≈ ±0.11 at most.
        assert!(wide.high - wide.low < 0.25 && wide.high - wide.low > 0.08, "{wide:?}");
    }

    #[test]
    fn the_same_seed_gives_the_same_interval_and_another_seed_another() {
        // The same numbers from the same seed (the README is written again
        // byte for byte), and the seed really drives the draws: a bootstrap
        // that ignored it, or drew from entropy, fails one of the two.
        let ours = [70.0, 90.0, 80.0, 65.0, 85.0];
        let baseline = [95.0, 105.0, 99.0];
        let a = stratified_bootstrap(&[&ours, &baseline], mean_saving_over_cases, 500, 3);
        let again = stratified_bootstrap(&[&ours, &baseline], mean_saving_over_cases, 500, 3);
        assert_eq!(a, again);
        let other = stratified_bootstrap(&[&ours, &baseline], mean_saving_over_cases, 500, 4);
        assert_eq!(a.point, other.point, "the point estimate does not resample");
        assert!((a.low, a.high) != (other.low, other.high), "seeds 3 and 4 drew the same resamples: {a:?}");
    }

    #[test]
    fn every_stratum_is_resampled_on_its_own() {
        // If the baseline's seeds were not resampled, a constant `ours`
        // would give an interval of zero width.
        let ours = [80.0; 4];
        let baseline = [90.0, 110.0, 100.0, 100.0];
        let interval = stratified_bootstrap(&[&ours, &baseline], mean_saving_over_cases, 2000, 5);
        assert!(interval.high - interval.low > 0.02, "{interval:?}");
    }
}
