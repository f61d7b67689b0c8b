//! Session traces: every line exchanged, both directions, in order.
//!
//! A trace is a text file. The first line is [`TRACE_HEADER`]; lines that
//! start with `#` are comments. Every other line is one exchanged line:
//!
//! ```text
//! E 2 0 4 0 0 0e+00 -1.1e+01 2e+01 0e+00 0e+00       <- sent by EnergyPlus
//! S 2 0 2 0 0 0e+00 1.5e+01 3e+01                     <- sent by the server
//! E @0.412733 2 1                                     <- with a time stamp
//! ```
//!
//! The direction letter is followed by an optional `@seconds` (since the
//! session was accepted) and the line itself, without its `\n`, escaped as
//! Rust's `escape_ascii` does (so garbage bytes survive the round trip).
//!
//! Among the comments before the first exchanged line, one that starts
//! with `# context: ` says what ran the session (the model, weather, period
//! and controller), in a form that the recording program chose and reads
//! back ([`read_context`]); this crate keeps it as text. Traces written
//! before there was a context have none.

use std::fs::File;
use std::io::{self, BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The first line of every trace file.
pub const TRACE_HEADER: &str = "# octopus trace v1";

/// The comment that holds a trace's context.
const CONTEXT_PREFIX: &str = "# context: ";

/// A trace to write: where, with time stamps or not, and what made it.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub path: PathBuf,
    pub timestamps: bool,
    /// One line, written as the `# context: ` comment.
    pub context: Option<String>,
}

/// Who wrote a traced line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// EnergyPlus (or whatever client) sent it to the server.
    FromEnergyPlus,
    /// The server sent it to EnergyPlus.
    FromServer,
}

impl Direction {
    fn letter(self) -> char {
        match self {
            Direction::FromEnergyPlus => 'E',
            Direction::FromServer => 'S',
        }
    }
}

/// One traced line.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceLine {
    pub direction: Direction,
    /// Seconds since the session was accepted, where the trace has them.
    pub at: Option<f64>,
    /// The line as sent, without its `\n`.
    pub bytes: Vec<u8>,
}

/// A trace that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("cannot read trace {path}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path} is not an octopus trace (its first line is not \"{TRACE_HEADER}\")")]
    NotATrace { path: PathBuf },
    #[error("{path}:{line}: {reason}")]
    Malformed { path: PathBuf, line: usize, reason: String },
}

/// The lines of the trace at `path` after its header, which is checked.
fn lines_after_header(path: &Path) -> Result<io::Lines<io::BufReader<File>>, TraceError> {
    let io_error = |source| TraceError::Io { path: path.to_owned(), source };
    let mut lines = io::BufReader::new(File::open(path).map_err(io_error)?).lines();
    match lines.next() {
        Some(Ok(first)) if first == TRACE_HEADER => Ok(lines),
        Some(Err(e)) => Err(io_error(e)),
        _ => Err(TraceError::NotATrace { path: path.to_owned() }),
    }
}

/// Reads a whole trace file.
pub fn read_trace(path: &Path) -> Result<Vec<TraceLine>, TraceError> {
    let io_error = |source| TraceError::Io { path: path.to_owned(), source };
    let mut traced = Vec::new();
    for (index, line) in lines_after_header(path)?.enumerate() {
        let line = line.map_err(io_error)?;
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let malformed = |reason: String| TraceError::Malformed { path: path.to_owned(), line: index + 2, reason };
        traced.push(parse_trace_line(&line).map_err(malformed)?);
    }
    Ok(traced)
}

/// The context a trace's header holds, if it has one.
pub fn read_context(path: &Path) -> Result<Option<String>, TraceError> {
    let io_error = |source| TraceError::Io { path: path.to_owned(), source };
    for line in lines_after_header(path)? {
        let line = line.map_err(io_error)?;
        if !line.starts_with('#') {
            break;
        }
        if let Some(context) = line.strip_prefix(CONTEXT_PREFIX) {
            return Ok(Some(context.to_owned()));
        }
    }
    Ok(None)
}

fn parse_trace_line(line: &str) -> Result<TraceLine, String> {
    let (letter, rest) = line.split_once(' ').ok_or("expected a direction and a line")?;
    let direction = match letter {
        "E" => Direction::FromEnergyPlus,
        "S" => Direction::FromServer,
        other => return Err(format!("unknown direction {other:?} (expected E or S)")),
    };
    let (at, escaped) = match rest.strip_prefix('@') {
        Some(stamped) => {
            let (stamp, escaped) = stamped.split_once(' ').unwrap_or((stamped, ""));
            (Some(stamp.parse::<f64>().map_err(|e| format!("bad time stamp {stamp:?}: {e}"))?), escaped)
        }
        None => (None, rest),
    };
    Ok(TraceLine { direction, at, bytes: unescape(escaped)? })
}

/// Undoes `<[u8]>::escape_ascii`.
fn unescape(text: &str) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::with_capacity(text.len());
    let mut chars = text.bytes();
    while let Some(b) = chars.next() {
        if b != b'\\' {
            bytes.push(b);
            continue;
        }
        match chars.next() {
            Some(b'n') => bytes.push(b'\n'),
            Some(b'r') => bytes.push(b'\r'),
            Some(b't') => bytes.push(b'\t'),
            Some(c @ (b'\\' | b'\'' | b'"')) => bytes.push(c),
            Some(b'x') => {
                let hex = [chars.next(), chars.next()];
                let [Some(hi), Some(lo)] = hex else {
                    return Err("truncated \\x escape".into());
                };
                let digits = std::str::from_utf8(&[hi, lo]).map_err(|e| e.to_string())?.to_owned();
                bytes.push(u8::from_str_radix(&digits, 16).map_err(|_| format!("bad \\x escape {digits:?}"))?);
            }
            other => return Err(format!("unknown escape \\{}", other.map(char::from).unwrap_or(' '))),
        }
    }
    Ok(bytes)
}

/// Writes a session's lines to a trace file as they are exchanged.
#[derive(Debug)]
pub struct Recorder {
    out: BufWriter<File>,
    path: PathBuf,
    started: Instant,
    timestamps: bool,
}

impl Recorder {
    /// Creates (or truncates) `path`; `timestamps` adds `@seconds` to each line.
    pub fn create(path: &Path, timestamps: bool) -> io::Result<Recorder> {
        // A month's trace is a few MB: a large buffer keeps its writes to
        // disk out of most of the server's turns it records.
        let mut out = BufWriter::with_capacity(1 << 20, File::create(path)?);
        writeln!(out, "{TRACE_HEADER}")?;
        Ok(Recorder { out, path: path.to_owned(), started: Instant::now(), timestamps })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Adds the `# context: ` comment; `context` is one line.
    pub fn context(&mut self, context: &str) -> io::Result<()> {
        assert!(!context.contains('\n'), "a trace's context is one line");
        writeln!(self.out, "{CONTEXT_PREFIX}{}", context.replace('\n', " "))
    }

    /// Adds a `# ` comment line (layouts, provenance).
    pub fn comment(&mut self, text: &str) -> io::Result<()> {
        for line in text.lines() {
            writeln!(self.out, "# {line}")?;
        }
        Ok(())
    }

    /// Restarts the time stamps' clock (at accept).
    pub fn restart_clock(&mut self) {
        self.started = Instant::now();
    }

    pub fn record(&mut self, direction: Direction, line: &[u8]) -> io::Result<()> {
        let line = line.strip_suffix(b"\n").unwrap_or(line);
        write!(self.out, "{} ", direction.letter())?;
        if self.timestamps {
            // `@seconds` to the microsecond, written from the integer
            // microseconds: no float formatting inside the turn that the
            // stamps time.
            let micros = self.started.elapsed().as_micros();
            write!(self.out, "@{}.{:06} ", micros / 1_000_000, micros % 1_000_000)?;
        }
        // Protocol lines are digits, signs, points and spaces, which escape
        // to themselves: written as they are, the escaping's per-byte
        // formatting stays out of the timed server's turn.
        if line.iter().all(|&b| matches!(b, b' '..=b'~') && !matches!(b, b'\'' | b'"' | b'\\')) {
            self.out.write_all(line)?;
            self.out.write_all(b"\n")
        } else {
            writeln!(self.out, "{}", line.escape_ascii())
        }
    }

    pub fn finish(mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_all()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_written_as_its_ascii_escape_whichever_path_writes_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("session.trace");
        let lines: [&[u8]; 7] = [
            b"2 0 3 0 0 9.000000000000000e+02 -1.5 2.25e-03 ",
            b"2 1 ",
            b"",
            b"quote ' and \" inside",
            b"back\\slash",
            b"tab\tand bell\x07",
            &[0x80, 0xff, b'2', b' '],
        ];
        let mut recorder = Recorder::create(&path, false).unwrap();
        for line in lines {
            recorder.record(Direction::FromServer, line).unwrap();
        }
        recorder.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let written: Vec<&str> = text.lines().skip(1).collect();
        let expected: Vec<String> = lines.iter().map(|line| format!("S {}", line.escape_ascii())).collect();
        assert_eq!(written, expected);
    }

    #[test]
    fn lines_round_trip_through_a_trace_file_garbage_included() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("session.trace");
        let garbage = [0x80u8, 0x00, b'\\', b'"', b' ', b'2', b' ', b'-', b'1', b'0', b' '];
        for timestamps in [false, true] {
            let mut recorder = Recorder::create(&path, timestamps).unwrap();
            recorder.comment("layout: 2 inputs\nsecond line").unwrap();
            recorder.record(Direction::FromEnergyPlus, b"2 0 1 0 0 0e+00 1e+00 ").unwrap();
            recorder.record(Direction::FromServer, b"2 0 1 0 0 0e+00 2e+00 \n").unwrap();
            recorder.record(Direction::FromEnergyPlus, &garbage).unwrap();
            recorder.finish().unwrap();

            let lines = read_trace(&path).unwrap();
            let bytes: Vec<_> = lines.iter().map(|l| (l.direction, l.bytes.clone())).collect();
            assert_eq!(
                bytes,
                vec![
                    (Direction::FromEnergyPlus, b"2 0 1 0 0 0e+00 1e+00 ".to_vec()),
                    (Direction::FromServer, b"2 0 1 0 0 0e+00 2e+00 ".to_vec()),
                    (Direction::FromEnergyPlus, garbage.to_vec()),
                ]
            );
            assert_eq!(lines.iter().all(|l| l.at.is_some()), timestamps);
            if timestamps {
                let stamps: Vec<f64> = lines.iter().map(|l| l.at.unwrap()).collect();
                assert!(stamps.windows(2).all(|w| w[0] <= w[1]) && stamps[0] < 1.0, "{stamps:?}");
                let text = std::fs::read_to_string(&path).unwrap();
                let stamp = text.lines().find(|l| l.starts_with("E ")).unwrap().split(' ').nth(1).unwrap();
                assert!(
                    stamp.len() == "@0.000000".len() && stamp.starts_with("@0."),
                    "seconds to the microsecond: {stamp}"
                );
            }
        }
    }

    #[test]
    fn the_context_is_read_back_from_the_header_and_old_traces_have_none() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("session.trace");
        let cases: [(Option<&str>, &str); 2] = [(Some("{\"model\": \"office\"}"), "with"), (None, "without")];
        for (context, label) in cases {
            let mut recorder = Recorder::create(&path, false).unwrap();
            recorder.comment("inputs: a\noutputs: b").unwrap();
            if let Some(context) = context {
                recorder.context(context).unwrap();
            }
            recorder.record(Direction::FromEnergyPlus, b"2 0 1 0 0 0e+00 1e+00 ").unwrap();
            // A comment among the exchanged lines is not the header's.
            recorder.comment("context: not this one").unwrap();
            recorder.finish().unwrap();
            assert_eq!(read_context(&path).unwrap().as_deref(), context, "{label}");
            assert_eq!(read_trace(&path).unwrap().len(), 1, "{label}: the context is no exchanged line");
        }
    }

    #[test]
    fn a_file_without_the_header_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("not.trace");
        std::fs::write(&path, "E 2 1 \n").unwrap();
        assert!(matches!(read_trace(&path), Err(TraceError::NotATrace { .. })));
    }

    #[test]
    fn malformed_lines_name_their_line_number() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.trace");
        std::fs::write(&path, format!("{TRACE_HEADER}\nE 2 1 \nX 2 1 \n")).unwrap();
        let error = read_trace(&path).unwrap_err().to_string();
        assert!(error.ends_with("bad.trace:3: unknown direction \"X\" (expected E or S)"), "{error}");
    }
}
