//! Energy per calendar day from a run's `steps.csv`: what the main cases'
//! `daily.csv` holds for the report's daily-energy figures
//! (`octopus report --daily`, which `scripts/experiments.sh` calls when it
//! exports a comparison).

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{invalid, Error, Result};

/// (day, kWh) in order, from `steps.csv`'s `datetime` and `energy_kwh`
/// columns. A step is stamped with its end, so the one ending at 0:00
/// belongs to the day before.
pub fn daily_energy(steps_csv: &str) -> Result<Vec<(String, f64)>> {
    let mut lines = steps_csv.lines();
    let header: Vec<&str> =
        lines.next().ok_or_else(|| Error::Invalid("steps.csv is empty".to_owned()))?.split(',').collect();
    let column = |name: &str| {
        header.iter().position(|&c| c == name).ok_or_else(|| Error::Invalid(format!("steps.csv has no {name}")))
    };
    let (at, energy) = (column("datetime")?, column("energy_kwh")?);
    let mut days: Vec<(String, f64)> = Vec::new();
    for (number, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        let (Some(stamp), Some(kwh)) = (fields.get(at), fields.get(energy)) else {
            invalid!("steps.csv line {} has {} fields", number + 2, fields.len());
        };
        let kwh: f64 = kwh
            .parse()
            .map_err(|error| Error::Invalid(format!("steps.csv line {}: energy_kwh {kwh:?}: {error}", number + 2)))?;
        let day = match (stamp.get(..10), stamp.get(11..)) {
            (Some(_), Some("00:00:00")) if !days.is_empty() => {
                days.last().map(|(day, _)| day.clone()).unwrap_or_default()
            }
            (Some(day), _) => day.to_owned(),
            _ => invalid!("steps.csv line {}: datetime {stamp:?}", number + 2),
        };
        match days.last_mut() {
            Some((last, total)) if *last == day => *total += kwh,
            _ => days.push((day, kwh)),
        }
    }
    Ok(days)
}

/// `daily.csv` for a comparison folder: each controller's folder with a
/// `steps.csv`, its days in order, controllers by name.
pub fn daily_csv(comparison: &Path) -> Result<String> {
    let mut controllers: Vec<_> = std::fs::read_dir(comparison)
        .map_err(Error::read(comparison))?
        .flatten()
        .map(|entry| entry.path())
        .filter(|path| path.join("steps.csv").is_file())
        .collect();
    controllers.sort();
    let mut text = String::from("controller,day,energy_kwh\n");
    for controller in controllers {
        let steps = controller.join("steps.csv");
        let csv = std::fs::read_to_string(&steps).map_err(Error::read(&steps))?;
        let name = controller.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        for (day, kwh) in
            daily_energy(&csv).map_err(|error| Error::Steps { path: steps.clone(), source: Box::new(error) })?
        {
            let _ = writeln!(text, "{name},{day},{kwh:.6}");
        }
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_ending_at_midnight_counts_for_the_day_before() {
        let steps = "time_s,datetime,energy_kwh\n\
                     900,2017-01-09 23:45:00,1.0\n\
                     1800,2017-01-10 00:00:00,2.0\n\
                     2700,2017-01-10 00:15:00,4.0\n\
                     3600,2017-01-10 23:59:00,8.0\n\
                     4500,2017-01-11 00:00:00,16.0\n";
        assert_eq!(daily_energy(steps).unwrap(), [("2017-01-09".to_owned(), 3.0), ("2017-01-10".to_owned(), 28.0)]);
        // The first step of a period ending at midnight opens its own day.
        let first = "datetime,energy_kwh\n2017-01-10 00:00:00,1.5\n2017-01-10 00:15:00,0.5\n";
        assert_eq!(daily_energy(first).unwrap(), [("2017-01-10".to_owned(), 2.0)]);
        assert!(daily_energy("datetime\n2017-01-10 00:15:00\n").unwrap_err().to_string().contains("no energy_kwh"));
    }
}
