//! Per-episode weather variation: Ornstein–Uhlenbeck noise on the dry-bulb
//! temperature, as Sinergym perturbs its weather files, and an optional
//! scale on the solar fields.

use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

use crate::epw::{Epw, Field};

/// An Ornstein–Uhlenbeck process sampled every hour:
/// dx = −(x − μ)/τ dt + σ √(2/τ) dW, whose stationary distribution has mean
/// μ and standard deviation σ, and whose lag-1 autocorrelation is e^(−1/τ).
///
/// Sampled with the exact discretisation, and started from the stationary
/// distribution, so that every hour of the year has the same statistics.
/// (Sinergym takes Euler steps from x = 0: for τ ≫ 1 h the two agree.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrnsteinUhlenbeck {
    /// Stationary standard deviation, °C.
    pub sigma: f64,
    /// Stationary mean, °C.
    pub mu: f64,
    /// Time constant, hours.
    pub tau_hours: f64,
}

impl OrnsteinUhlenbeck {
    /// `n` hourly values from the seeded generator.
    pub fn sample(&self, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let decay = (-1.0 / self.tau_hours).exp();
        let kick = self.sigma * (1.0 - decay * decay).sqrt();
        let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut x = self.mu + self.sigma * normal();
        let mut series = Vec::with_capacity(n);
        for _ in 0..n {
            series.push(x);
            x = self.mu + (x - self.mu) * decay + kick * normal();
        }
        series
    }
}

/// How one training episode's weather differs from the file's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variation {
    /// Added to the dry-bulb temperature, hour by hour.
    pub temperature: OrnsteinUhlenbeck,
    /// The solar radiation and illuminance fields are scaled by one factor
    /// per episode, drawn uniformly from [1 − spread, 1 + spread]; 0 is off.
    pub solar_spread: f64,
}

impl Variation {
    /// The file with this episode's variation applied. Relative humidity is
    /// kept, so the dew point moves with the dry bulb and never exceeds it.
    pub fn apply(&self, epw: &Epw, seed: u64) -> Epw {
        let mut varied = epw.clone();
        let noise = self.temperature.sample(varied.records.len(), seed);
        let solar = if self.solar_spread > 0.0 {
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ 0x5eed_5014);
            Some(1.0 + self.solar_spread * rng.random_range(-1.0..=1.0))
        } else {
            None
        };
        for (record, delta) in varied.records.iter_mut().zip(noise) {
            let (Ok(dry_bulb), Ok(humidity)) = (record.get(Field::DryBulb), record.get(Field::RelativeHumidity)) else {
                continue;
            };
            let dry_bulb = dry_bulb + delta;
            record.set(Field::DryBulb, dry_bulb, 1);
            if humidity > 0.0 && humidity <= 100.0 {
                record.set(Field::DewPoint, dew_point(dry_bulb, humidity).min(dry_bulb), 1);
            }
            if let Some(scale) = solar {
                for field in Field::SOLAR {
                    // 9999 and the like mark missing data: leave them.
                    if let Ok(value) = record.get(field).map(|v| v.min(f64::MAX)) {
                        if (0.0..9000.0).contains(&value) {
                            record.set(field, value * scale, 0);
                        }
                    }
                }
            }
        }
        varied
    }
}

/// The dew point (°C) of air at `dry_bulb` °C and `relative_humidity` %,
/// by the Magnus formula (Sonntag's constants over water, ±0.35 °C from
/// −45 to 60 °C).
pub fn dew_point(dry_bulb: f64, relative_humidity: f64) -> f64 {
    const B: f64 = 17.62;
    const C: f64 = 243.12;
    let gamma = (relative_humidity / 100.0).ln() + B * dry_bulb / (C + dry_bulb);
    C * gamma / (B - gamma)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mean(x: &[f64]) -> f64 {
        x.iter().sum::<f64>() / x.len() as f64
    }

    fn std(x: &[f64]) -> f64 {
        let m = mean(x);
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
    }

    fn lag1(x: &[f64]) -> f64 {
        let m = mean(x);
        let num: f64 = x.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum();
        num / x.iter().map(|v| (v - m).powi(2)).sum::<f64>()
    }

    #[test]
    fn noise_has_the_parameters_statistics() {
        // Ten years of hours: the sampling error of the mean of a process
        // with τ = 24 h is about σ·√(2τ/n) ≈ 0.07σ.
        let cases = [(1.0, 0.0, 24.0), (2.5, 0.5, 6.0), (0.5, -1.0, 48.0)];
        for (sigma, mu, tau_hours) in cases {
            let process = OrnsteinUhlenbeck { sigma, mu, tau_hours };
            let x = process.sample(87_600, 7);
            assert!((mean(&x) - mu).abs() < 0.15 * sigma, "mean {} for {process:?}", mean(&x));
            assert!((std(&x) / sigma - 1.0).abs() < 0.08, "std {} for {process:?}", std(&x));
            let expected = (-1.0 / tau_hours).exp();
            assert!((lag1(&x) - expected).abs() < 0.01, "lag-1 {} vs {expected} for {process:?}", lag1(&x));
        }
    }

    #[test]
    fn a_seed_gives_the_same_weather_and_another_seed_other_weather() {
        let process = OrnsteinUhlenbeck { sigma: 1.0, mu: 0.0, tau_hours: 24.0 };
        assert_eq!(process.sample(100, 3), process.sample(100, 3));
        assert_ne!(process.sample(100, 3), process.sample(100, 4));
    }

    #[test]
    fn dew_point_by_the_magnus_formula() {
        // At saturation the dew point is the dry bulb; 20 °C at 50 % gives 9.3 °C.
        let cases = [(20.0, 100.0, 20.0), (20.0, 50.0, 9.26), (-10.0, 80.0, -12.8), (30.0, 30.0, 10.5)];
        for (dry_bulb, humidity, expected) in cases {
            let dew = dew_point(dry_bulb, humidity);
            assert!((dew - expected).abs() < 0.1, "{dry_bulb} °C {humidity} %: {dew}");
        }
    }

    #[test]
    fn variation_moves_dry_bulb_and_dew_point_together() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw");
        let epw = Epw::read(&path).unwrap();
        let variation =
            Variation { temperature: OrnsteinUhlenbeck { sigma: 2.0, mu: 0.0, tau_hours: 24.0 }, solar_spread: 0.2 };
        let varied = variation.apply(&epw, 11);
        let mut moved = 0;
        for (before, after) in epw.records.iter().zip(&varied.records) {
            let t = after.get(Field::DryBulb).unwrap();
            let dew = after.get(Field::DewPoint).unwrap();
            let rh = after.get(Field::RelativeHumidity).unwrap();
            assert_eq!(rh, before.get(Field::RelativeHumidity).unwrap(), "humidity is kept");
            assert!(dew <= t, "dew point {dew} above dry bulb {t}");
            if rh > 0.0 {
                // Both fields are written to 0.1 °C.
                assert!((dew - dew_point(t, rh)).abs() <= 0.1, "dew point {dew} for {t} °C at {rh} %");
            }
            if (t - before.get(Field::DryBulb).unwrap()).abs() > 0.05 {
                moved += 1;
            }
        }
        assert!(moved > 8000, "{moved} of 8760 hours changed");
        let noon = 4000;
        let ratio = varied.records[noon].get(Field::GlobalHorizontalRadiation).unwrap()
            / epw.records[noon].get(Field::GlobalHorizontalRadiation).unwrap();
        assert!((0.8..=1.2).contains(&ratio), "solar scaled by {ratio}");
        let again = variation.apply(&epw, 11);
        assert_eq!(again, varied);
    }
}
