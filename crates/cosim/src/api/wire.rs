//! The worker's configuration, as its arguments (the exchange itself is in
//! shared memory: `waiting`).

use std::path::PathBuf;
use std::time::Duration;

use octopus_idf::Reporting;

use super::shared_page::Waiting;

/// What a worker runs, passed as its arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerConfig {
    pub library: PathBuf,
    /// Where EnergyPlus's messages go (`energyplus.log`).
    pub log: PathBuf,
    /// `energyplus`'s own arguments (`--weather`, `--output-directory`, … the IDF).
    pub energyplus_args: Vec<String>,
    /// Each output's key, variable name and how EnergyPlus keeps it.
    pub outputs: Vec<(String, String, Reporting)>,
    /// The schedules the inputs set, in wire order.
    pub inputs: Vec<String>,
    /// Abort inside EnergyPlus at this exchange (tests).
    pub abort_at: Option<u64>,
    /// Send NaN as the first output at this exchange (tests).
    pub nan_at: Option<u64>,
    /// How the worker waits for the parent's answers.
    pub waiting: Waiting,
}

impl WorkerConfig {
    pub fn to_args(&self) -> Vec<String> {
        let mut args = vec!["--library".into(), self.library.to_string_lossy().into_owned()];
        args.extend(["--log".into(), self.log.to_string_lossy().into_owned()]);
        for (key, name, reporting) in &self.outputs {
            let kept = match (reporting.system_step, reporting.summed) {
                (true, true) => "system-sum",
                (true, false) => "system-average",
                (false, true) => "zone-sum",
                (false, false) => "zone-average",
            };
            args.extend(["--output".into(), key.clone(), name.clone(), kept.into()]);
        }
        for input in &self.inputs {
            args.extend(["--input".into(), input.clone()]);
        }
        if let Some(at) = self.abort_at {
            args.extend(["--abort-at".into(), at.to_string()]);
        }
        if let Some(at) = self.nan_at {
            args.extend(["--nan-at".into(), at.to_string()]);
        }
        if let Waiting::Spin(spin) = self.waiting {
            args.extend(["--spin-ns".into(), spin.as_nanos().to_string()]);
        }
        args.push("--".into());
        args.extend(self.energyplus_args.iter().cloned());
        args
    }

    pub fn from_args(args: impl IntoIterator<Item = String>) -> Result<WorkerConfig, String> {
        let mut args = args.into_iter();
        let mut next = |what: &str| args.next().ok_or_else(|| format!("{what} is missing"));
        let mut config = WorkerConfig {
            library: PathBuf::new(),
            log: PathBuf::new(),
            energyplus_args: Vec::new(),
            outputs: Vec::new(),
            inputs: Vec::new(),
            abort_at: None,
            nan_at: None,
            waiting: Waiting::Sleep,
        };
        loop {
            match next("--")?.as_str() {
                "--library" => config.library = next("the library")?.into(),
                "--log" => config.log = next("the log")?.into(),
                "--output" => {
                    let (key, name, kept) = (next("the key")?, next("the variable")?, next("how it is kept")?);
                    let reporting = match kept.as_str() {
                        "system-sum" => Reporting { system_step: true, summed: true },
                        "system-average" => Reporting { system_step: true, summed: false },
                        "zone-sum" => Reporting { system_step: false, summed: true },
                        "zone-average" => Reporting { system_step: false, summed: false },
                        other => return Err(format!("unknown reporting {other:?}")),
                    };
                    config.outputs.push((key, name, reporting));
                }
                "--input" => config.inputs.push(next("the schedule")?),
                "--abort-at" => {
                    config.abort_at = Some(next("the exchange")?.parse().map_err(|e| format!("--abort-at: {e}"))?)
                }
                "--nan-at" => {
                    config.nan_at = Some(next("the exchange")?.parse().map_err(|e| format!("--nan-at: {e}"))?)
                }
                "--spin-ns" => {
                    let nanos = next("the spin")?.parse().map_err(|e| format!("--spin-ns: {e}"))?;
                    config.waiting = Waiting::Spin(Duration::from_nanos(nanos));
                }
                "--" => break,
                other => return Err(format!("unknown argument {other:?}")),
            }
        }
        config.energyplus_args = args.collect();
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_configuration_goes_through_arguments_and_back() {
        let config = WorkerConfig {
            library: "/x/libenergyplusapi.so".into(),
            log: "/run/energyplus.log".into(),
            energyplus_args: vec!["--weather".into(), "a b.epw".into(), "in.idf".into()],
            outputs: vec![
                ("OFFICE".into(), "Zone Mean Air Temperature".into(), Reporting { system_step: false, summed: false }),
                ("Fan".into(), "Fan Electricity Energy".into(), Reporting { system_step: true, summed: true }),
            ],
            inputs: vec!["HtgSP".into(), "Slat Angle".into()],
            abort_at: Some(50),
            nan_at: Some(7),
            waiting: Waiting::Spin(Duration::from_micros(2500)),
        };
        assert_eq!(WorkerConfig::from_args(config.to_args()).unwrap(), config);
        let sleeping = WorkerConfig { waiting: Waiting::Sleep, abort_at: None, nan_at: None, ..config };
        assert_eq!(WorkerConfig::from_args(sleeping.to_args()).unwrap(), sleeping);
        assert!(WorkerConfig::from_args(["--frob".to_owned()]).unwrap_err().contains("--frob"));
    }
}
