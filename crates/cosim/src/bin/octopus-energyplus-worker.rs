//! One EnergyPlus run through its C API, for the Octopus that started this
//! process: the configuration comes as arguments and the exchanges as
//! frames over stdin and stdout (`octopus_cosim::api::wire`); EnergyPlus's
//! messages go to the log file named. A process per run: EnergyPlus 25.2
//! does not survive a second state in one process (see
//! `octopus_cosim::api`), and a crash of it ends this process only.

use std::io::{BufReader, Read, Write};
use std::process::ExitCode;

use octopus_cosim::api::inside::{self, Peer};
use octopus_cosim::api::wire::{FromWorker, WorkerConfig, ANSWER, STOP};
use octopus_cosim::api::Library;

/// The parent, over this process's stdin and stdout.
struct Parent {
    answers: BufReader<std::fs::File>,
    /// Stdout as a plain file: `std::io::Stdout` is line-buffered, and a
    /// frame's bytes hold newlines, each of which would be a write of its own.
    frames: std::fs::File,
    buffer: Vec<u8>,
}

impl Parent {
    fn new() -> Parent {
        use std::os::fd::FromRawFd;
        // SAFETY: this process's stdin and stdout, used only here from now on.
        let (stdin, stdout) = unsafe { (std::fs::File::from_raw_fd(0), std::fs::File::from_raw_fd(1)) };
        Parent { answers: BufReader::new(stdin), frames: stdout, buffer: Vec::new() }
    }

    /// One frame, in one write.
    fn send(&mut self, frame: &FromWorker) -> std::io::Result<()> {
        self.buffer.clear();
        frame.encode(&mut self.buffer);
        self.frames.write_all(&self.buffer)
    }
}

impl Peer for Parent {
    fn exchange(&mut self, time: f64, outputs: &[f64], inputs: &mut [f64]) -> Result<(), String> {
        let gone = |e: std::io::Error| format!("the parent is gone: {e}");
        self.send(&FromWorker::Step { time, outputs: outputs.to_vec() }).map_err(gone)?;
        let mut tag = [0u8];
        self.answers.read_exact(&mut tag).map_err(gone)?;
        match tag[0] {
            ANSWER => {
                let mut value = [0u8; 8];
                for input in inputs.iter_mut() {
                    self.answers.read_exact(&mut value).map_err(gone)?;
                    *input = f64::from_le_bytes(value);
                }
                Ok(())
            }
            STOP => Err("the parent stopped the run".into()),
            other => Err(format!("the parent answered with tag {other}")),
        }
    }
}

fn main() -> ExitCode {
    let config = match WorkerConfig::from_args(std::env::args().skip(1)) {
        Ok(config) => config,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: {error}");
            return ExitCode::from(2);
        }
    };
    let library = match Library::load(&config.library) {
        Ok(library) => library,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: {error}");
            return ExitCode::from(2);
        }
    };
    let log = match std::fs::OpenOptions::new().create(true).append(true).open(&config.log) {
        Ok(log) => log,
        Err(error) => {
            eprintln!("octopus-energyplus-worker: cannot open {}: {error}", config.log.display());
            return ExitCode::from(2);
        }
    };
    let mut parent = Parent::new();
    let ended = inside::run(&library, &config, &mut parent, log);
    if let Some(why) = &ended.stopped {
        eprintln!("octopus-energyplus-worker: stopped: {why}");
    }
    let _ = parent.send(&FromWorker::Finished { code: ended.code });
    let status = if ended.code == 0 && ended.stopped.is_none() { 0 } else { 1 };
    // Straight out: EnergyPlus's static destructors and the unmapping of its
    // 50 MB library took about 40 ms of every run's end, and there is nothing
    // left to flush (the log is written unbuffered, the frames are sent).
    // SAFETY: ends the process at once.
    unsafe { libc::_exit(status) }
}
