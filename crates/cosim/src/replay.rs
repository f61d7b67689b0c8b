//! A recorded session played back to a controller, without EnergyPlus: the
//! trace's EnergyPlus lines go to the server over a stream (a socket or an
//! in-memory pipe), and every server line is checked against the recorded
//! one. The replay harness of the tests and `octopus replay` both use it.

use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncWrite, AsyncWriteExt, BufReader};

use crate::trace::{Direction, TraceLine};

/// How a replay diverged from its trace.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum Divergence {
    /// The server sent `got` where the trace has `expected` (trace line `index`).
    #[error("at trace line {index}: the controller answered\n  {got}\nwhere the recording has\n  {expected}")]
    Reply { index: usize, expected: String, got: String },
    /// The server closed the connection where the trace has a reply.
    #[error("at trace line {index}: the session ended where the recording has\n  {expected}")]
    Closed { index: usize, expected: String },
}

/// What a replay did.
#[derive(Debug, PartialEq)]
pub struct Replayed {
    /// EnergyPlus lines sent.
    pub sent: usize,
    /// Server lines received, each equal to the recorded one.
    pub replies: usize,
}

/// Plays EnergyPlus's side of `trace` into `stream`, connected to a server,
/// checking every server line against the recorded one.
pub async fn play<S: AsyncRead + AsyncWrite + Unpin>(trace: &[TraceLine], stream: S) -> Result<Replayed, Divergence> {
    let (read, mut write) = tokio::io::split(stream);
    let mut read = BufReader::new(read);
    let mut replayed = Replayed { sent: 0, replies: 0 };
    let mut line = Vec::new();
    for (index, traced) in trace.iter().enumerate() {
        match traced.direction {
            Direction::FromEnergyPlus => {
                let mut bytes = traced.bytes.clone();
                bytes.push(b'\n');
                if write.write_all(&bytes).await.is_err() {
                    // The server hung up, as it does after an error; the
                    // next expected reply reports it.
                    continue;
                }
                replayed.sent += 1;
            }
            Direction::FromServer => {
                line.clear();
                let expected = String::from_utf8_lossy(&traced.bytes).into_owned();
                match read.read_until(b'\n', &mut line).await {
                    Ok(0) | Err(_) => return Err(Divergence::Closed { index, expected }),
                    Ok(_) => {}
                }
                let got = line.strip_suffix(b"\n").unwrap_or(&line);
                if got != traced.bytes.as_slice() {
                    return Err(Divergence::Reply { index, expected, got: String::from_utf8_lossy(got).into_owned() });
                }
                replayed.replies += 1;
            }
        }
    }
    Ok(replayed)
}
