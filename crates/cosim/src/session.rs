//! One co-simulation session: the lock-step loop in which EnergyPlus writes
//! a line, the controller decides, and the server answers.

use std::fmt;
use std::io;
use std::time::{Duration, Instant};

use bytes::BytesMut;
use octopus_bcvtb::config::{Input, OutputVariable};
use octopus_bcvtb::{decode_line, encode, DecodeError, DecodeErrorKind, ErrorCode, Message, Values};
use octopus_control::{ControlError, Controller, Layout, SessionEnd, Step};
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::time::timeout;

use crate::connection::{Connection, ConnectionError};
use crate::trace::{Direction, Recorder};

/// One value the server sends EnergyPlus each step, with the range a
/// controller may set it to.
#[derive(Debug, Clone, PartialEq)]
pub struct InputSpec {
    /// The `ExternalInterface:Schedule` or `:Variable` it drives, as named in the IDF.
    pub input: Input,
    pub min: f64,
    pub max: f64,
}

/// What a session exchanges, in wire order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SessionSpec {
    pub inputs: Vec<InputSpec>,
    pub outputs: Vec<OutputVariable>,
}

impl SessionSpec {
    /// The names a controller sees.
    pub fn layout(&self) -> Layout {
        Layout {
            inputs: self.inputs.iter().map(|i| i.input.name().to_owned()).collect(),
            outputs: self.outputs.iter().map(|o| format!("{}:{}", o.key, o.name)).collect(),
        }
    }
}

/// Limits on a session's patience and memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionOptions {
    /// How long to wait for the first line after the connection is accepted:
    /// EnergyPlus runs its warm-up days in between.
    pub first_message_timeout: Duration,
    /// How long to wait for each later line; EnergyPlus has no timeout of
    /// its own, so a stalled peer is detected here.
    pub read_timeout: Duration,
    /// The longest line accepted.
    pub max_line: usize,
}

impl Default for SessionOptions {
    fn default() -> SessionOptions {
        SessionOptions {
            first_message_timeout: Duration::from_secs(300),
            read_timeout: Duration::from_secs(60),
            max_line: octopus_bcvtb::frame::DEFAULT_MAX_LINE,
        }
    }
}

/// What a completed session did.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionSummary {
    /// Data messages exchanged, the one at t = 0 (the last warm-up step) included.
    pub exchanges: u64,
    /// Data messages after t = 0: the zone time steps of the run period.
    pub steps: u64,
    /// The time stamp of the last data message, seconds.
    pub last_time: f64,
    /// Controller values that were outside their input's range and clamped.
    pub clamped: u64,
    /// From accept to the acknowledged end of the simulation.
    pub wall: Duration,
}

/// A session that did not reach a clean end of simulation.
#[derive(Debug, thiserror::Error)]
#[error("at exchange {exchange}{}", .time.map(|t| format!(" (t = {t} s)")).unwrap_or_default())]
pub struct SessionError {
    /// The index of the exchange that failed (0 = the first line).
    pub exchange: u64,
    /// The time stamp of the last data message received, if any.
    pub time: Option<f64>,
    #[source]
    pub kind: SessionErrorKind,
}

/// What went wrong in a session.
#[derive(Debug, thiserror::Error)]
pub enum SessionErrorKind {
    #[error("reading from EnergyPlus failed")]
    Read(#[source] ConnectionError),
    #[error("writing to EnergyPlus failed")]
    Write(#[source] io::Error),
    #[error("EnergyPlus sent an invalid message")]
    Decode(#[source] DecodeError),
    #[error("EnergyPlus sent {found} values where variables.cfg lists {expected} outputs, in {excerpt}")]
    WrongOutputCount { expected: usize, found: usize, excerpt: String },
    #[error("the controller failed")]
    Controller(#[source] ControlError),
    #[error("the controller returned {value} for {input}; refusing to send a non-finite value")]
    NonFiniteInput { input: String, value: f64 },
    /// Over either transport: BCVTB's text and the API's doubles alike.
    #[error("EnergyPlus sent {value} for {output}; a controller is never given a non-finite value")]
    NonFiniteOutput { output: String, value: String },
    #[error("EnergyPlus closed the connection before the end of the simulation")]
    ClosedBeforeEnd,
    #[error("no message from EnergyPlus within {0:?}")]
    Timeout(Duration),
    #[error("the run was cancelled while it waited for EnergyPlus")]
    Cancelled,
    #[error("EnergyPlus reported that it {0}")]
    Reported(ErrorCode),
    #[error("writing the trace failed")]
    Record(#[source] io::Error),
}

impl fmt::Display for SessionSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} steps exchanged (+1 warm-up), simulated {:.1} days in {:.2} s wall",
            self.steps,
            self.last_time / 86400.0,
            self.wall.as_secs_f64()
        )?;
        if self.clamped > 0 {
            write!(f, ", {} values clamped", self.clamped)?;
        }
        Ok(())
    }
}

/// A line refused for a NaN or infinite output names that output, as the
/// API transport does; any other decoding error stays as it was.
fn non_finite_output(error: &DecodeError, line: &[u8], spec: &SessionSpec) -> SessionErrorKind {
    // Version, flag, three counts and the time come before the doubles.
    const BEFORE_DOUBLES: usize = 6;
    match error.kind {
        DecodeErrorKind::NonFinite { index: Some(index) } if index < spec.outputs.len() => {
            let output = &spec.outputs[index];
            let value = String::from_utf8_lossy(line)
                .split_whitespace()
                .nth(BEFORE_DOUBLES + index)
                .unwrap_or("a non-finite value")
                .to_owned();
            SessionErrorKind::NonFiniteOutput { output: format!("{} of {}", output.name, output.key), value }
        }
        _ => SessionErrorKind::Decode(error.clone()),
    }
}

/// How long to wait for EnergyPlus's follow-up lines after an error flag.
const ERROR_FOLLOW_UP_TIMEOUT: Duration = Duration::from_secs(5);

/// Runs the lock-step loop on an accepted connection until EnergyPlus ends
/// the simulation, acknowledging the end so that it can exit.
///
/// The caller has called [`Controller::start`] with `spec.layout()` (before
/// spawning EnergyPlus, so that a controller that does not fit the building
/// fails first); this calls [`Controller::finish`] however the session ends.
pub async fn run_session<S, C>(
    connection: &mut Connection<S>,
    spec: &SessionSpec,
    controller: &mut C,
    options: &SessionOptions,
    mut recorder: Option<&mut Recorder>,
) -> Result<SessionSummary, SessionError>
where
    S: AsyncRead + AsyncWrite + Unpin,
    C: Controller + ?Sized,
{
    let started = Instant::now();
    let mut state = LoopState { exchange: 0, time: None };
    let result = exchange_until_end(connection, spec, controller, options, &mut recorder, &mut state).await;
    controller.finish(if result.is_ok() { SessionEnd::Finished } else { SessionEnd::Failed });
    let fail = |kind| SessionError { exchange: state.exchange, time: state.time, kind };
    match result {
        Ok(mut summary) => {
            summary.wall = started.elapsed();
            Ok(summary)
        }
        Err(kind) => Err(fail(kind)),
    }
}

struct LoopState {
    exchange: u64,
    time: Option<f64>,
}

async fn exchange_until_end<S, C>(
    connection: &mut Connection<S>,
    spec: &SessionSpec,
    controller: &mut C,
    options: &SessionOptions,
    recorder: &mut Option<&mut Recorder>,
    state: &mut LoopState,
) -> Result<SessionSummary, SessionErrorKind>
where
    S: AsyncRead + AsyncWrite + Unpin,
    C: Controller + ?Sized,
{
    let mut summary = SessionSummary { exchanges: 0, steps: 0, last_time: 0.0, clamped: 0, wall: Duration::ZERO };
    let mut clamped_inputs = vec![false; spec.inputs.len()];
    let mut inputs = vec![0.0; spec.inputs.len()];
    let mut reply = BytesMut::with_capacity(64 + 32 * spec.inputs.len());

    loop {
        let wait = if state.exchange == 0 { options.first_message_timeout } else { options.read_timeout };
        let line = read(connection, wait).await?.ok_or(SessionErrorKind::ClosedBeforeEnd)?;
        record(recorder, Direction::FromEnergyPlus, &line)?;
        let decoded = decode_line(&line).map_err(|error| non_finite_output(&error, &line, spec))?;
        if decoded.skipped > 0 {
            tracing::debug!(skipped = decoded.skipped, "skipped garbage before an EnergyPlus message");
        }

        let values = match decoded.message {
            Message::Normal(values) => values,
            Message::Finished => {
                acknowledge(connection, recorder, &Message::Finished).await?;
                return Ok(summary);
            }
            Message::Error(code) => {
                tracing::error!(%code, "EnergyPlus reported an error");
                acknowledge(connection, recorder, &Message::Error(code)).await?;
                drain_error_follow_ups(connection, recorder).await;
                return Err(SessionErrorKind::Reported(code));
            }
        };
        state.time = Some(values.time());
        if values.doubles().len() != spec.outputs.len()
            || !values.integers().is_empty()
            || !values.booleans().is_empty()
        {
            return Err(SessionErrorKind::WrongOutputCount {
                expected: spec.outputs.len(),
                found: values.doubles().len() + values.integers().len() + values.booleans().len(),
                excerpt: format!("\"{}\"", line[..line.len().min(80)].escape_ascii()),
            });
        }

        let step = Step { time: values.time(), index: state.exchange, outputs: values.doubles() };
        controller.decide(&step, &mut inputs).map_err(SessionErrorKind::Controller)?;
        summary.clamped += check_inputs(&mut inputs, &spec.inputs, &mut clamped_inputs)?;

        let message = Message::Normal(Values::new(values.time(), inputs.clone()).expect("inputs were checked finite"));
        reply.clear();
        encode(&message, &mut reply);
        record(recorder, Direction::FromServer, &reply)?;
        connection.write_all(&reply).await.map_err(SessionErrorKind::Write)?;

        summary.exchanges += 1;
        if values.time() > 0.0 {
            summary.steps += 1;
        }
        summary.last_time = values.time();
        state.exchange += 1;
    }
}

/// A controller's values as EnergyPlus may get them, over either
/// transport: a non-finite one is refused (the run ends; NaN never reaches
/// EnergyPlus), an out-of-range one clamped to its input's bounds and
/// warned of once per input (`warned`). Returns how many were clamped.
pub(crate) fn check_inputs(
    values: &mut [f64],
    inputs: &[InputSpec],
    warned: &mut [bool],
) -> Result<u64, SessionErrorKind> {
    let mut clamped = 0;
    for ((value, input), warned) in values.iter_mut().zip(inputs).zip(warned) {
        if !value.is_finite() {
            return Err(SessionErrorKind::NonFiniteInput { input: input.input.name().to_owned(), value: *value });
        }
        if *value < input.min || *value > input.max {
            if !*warned {
                tracing::warn!(
                    input = %input.input.name(), value = *value, min = input.min, max = input.max,
                    "controller value out of range; clamping (warned once per input and run)"
                );
                *warned = true;
            }
            *value = value.clamp(input.min, input.max);
            clamped += 1;
        }
    }
    Ok(clamped)
}

async fn read<S: AsyncRead + AsyncWrite + Unpin>(
    connection: &mut Connection<S>,
    wait: Duration,
) -> Result<Option<bytes::Bytes>, SessionErrorKind> {
    match timeout(wait, connection.read_line()).await {
        Ok(result) => result.map_err(SessionErrorKind::Read),
        Err(_) => Err(SessionErrorKind::Timeout(wait)),
    }
}

fn record(recorder: &mut Option<&mut Recorder>, direction: Direction, line: &[u8]) -> Result<(), SessionErrorKind> {
    match recorder {
        Some(recorder) => recorder.record(direction, line).map_err(SessionErrorKind::Record),
        None => Ok(()),
    }
}

/// EnergyPlus waits for a line after each end or error flag before it goes
/// on; echoing the flag is the acknowledgement.
async fn acknowledge<S: AsyncRead + AsyncWrite + Unpin>(
    connection: &mut Connection<S>,
    recorder: &mut Option<&mut Recorder>,
    message: &Message,
) -> Result<(), SessionErrorKind> {
    let mut ack = BytesMut::new();
    encode(message, &mut ack);
    record(recorder, Direction::FromServer, &ack)?;
    connection.write_all(&ack).await.map_err(SessionErrorKind::Write)
}

/// After an error flag EnergyPlus sends `2 -1` and waits again; acknowledge
/// what follows until it closes, so that it exits instead of hanging.
async fn drain_error_follow_ups<S: AsyncRead + AsyncWrite + Unpin>(
    connection: &mut Connection<S>,
    recorder: &mut Option<&mut Recorder>,
) {
    while let Ok(Some(line)) = read(connection, ERROR_FOLLOW_UP_TIMEOUT).await {
        let _ = record(recorder, Direction::FromEnergyPlus, &line);
        match decode_line(&line).map(|d| d.message) {
            Ok(message @ (Message::Error(_) | Message::Finished)) => {
                if acknowledge(connection, recorder, &message).await.is_err() {
                    return;
                }
            }
            _ => return,
        }
    }
}
