//! What the parent and its EnergyPlus worker say to each other over the
//! worker's stdin and stdout: the worker's configuration as arguments, then
//! frames of little-endian numbers. Sans-IO: bytes in, values out.

use std::path::PathBuf;

use octopus_idf::Reporting;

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
                "--" => break,
                other => return Err(format!("unknown argument {other:?}")),
            }
        }
        config.energyplus_args = args.collect();
        Ok(config)
    }
}

/// A frame from the worker.
#[derive(Debug, Clone, PartialEq)]
pub enum FromWorker {
    /// An exchange: the outputs at `time`; the parent answers with the inputs.
    Step { time: f64, outputs: Vec<f64> },
    /// `energyplus()` returned this code; nothing follows.
    Finished { code: i32 },
}

const STEP: u8 = 1;
const FINISHED: u8 = 2;

/// The parent's answer to a step: the inputs, or a stop.
pub const ANSWER: u8 = 1;
pub const STOP: u8 = 0;

impl FromWorker {
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            FromWorker::Step { time, outputs } => {
                out.push(STEP);
                out.extend_from_slice(&time.to_le_bytes());
                out.extend_from_slice(&(outputs.len() as u32).to_le_bytes());
                for value in outputs {
                    out.extend_from_slice(&value.to_le_bytes());
                }
            }
            FromWorker::Finished { code } => {
                out.push(FINISHED);
                out.extend_from_slice(&code.to_le_bytes());
            }
        }
    }

    /// How many bytes follow a frame's tag byte, knowing the outputs' count.
    pub fn body_len(tag: u8, outputs: usize) -> Option<usize> {
        match tag {
            STEP => Some(8 + 4 + 8 * outputs),
            FINISHED => Some(4),
            _ => None,
        }
    }

    /// A frame from its tag and body.
    pub fn decode(tag: u8, body: &[u8]) -> Result<FromWorker, String> {
        let f64_at = |at: usize| f64::from_le_bytes(body[at..at + 8].try_into().expect("8 bytes"));
        match tag {
            STEP => {
                let count = u32::from_le_bytes(body[8..12].try_into().expect("4 bytes")) as usize;
                if body.len() != 12 + 8 * count {
                    return Err(format!("a step of {count} outputs in {} bytes", body.len()));
                }
                Ok(FromWorker::Step { time: f64_at(0), outputs: (0..count).map(|i| f64_at(12 + 8 * i)).collect() })
            }
            FINISHED => Ok(FromWorker::Finished { code: i32::from_le_bytes(body[..4].try_into().expect("4 bytes")) }),
            other => Err(format!("unknown frame tag {other}")),
        }
    }
}

/// The parent's answer: `ANSWER` and the inputs, or `STOP`.
pub fn encode_answer(inputs: Option<&[f64]>, out: &mut Vec<u8>) {
    match inputs {
        Some(inputs) => {
            out.push(ANSWER);
            for value in inputs {
                out.extend_from_slice(&value.to_le_bytes());
            }
        }
        None => out.push(STOP),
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
        };
        assert_eq!(WorkerConfig::from_args(config.to_args()).unwrap(), config);
        assert!(WorkerConfig::from_args(["--frob".to_owned()]).unwrap_err().contains("--frob"));
    }

    #[test]
    fn frames_decode_as_they_were_encoded() {
        for frame in [
            FromWorker::Step { time: 900.0, outputs: vec![-1.5, f64::MAX, 0.0] },
            FromWorker::Step { time: 0.0, outputs: vec![] },
            FromWorker::Finished { code: -3 },
        ] {
            let mut bytes = Vec::new();
            frame.encode(&mut bytes);
            let outputs = match &frame {
                FromWorker::Step { outputs, .. } => outputs.len(),
                FromWorker::Finished { .. } => 0,
            };
            assert_eq!(FromWorker::body_len(bytes[0], outputs), Some(bytes.len() - 1));
            assert_eq!(FromWorker::decode(bytes[0], &bytes[1..]).unwrap(), frame);
        }
        assert!(FromWorker::decode(9, &[]).is_err());
    }
}
