//! The socket side of a session: reads framed lines and writes bytes, and
//! nothing else. Parsing is the protocol crate's job.

use std::io;

use bytes::{Bytes, BytesMut};
use octopus_bcvtb::frame::{self, LineTooLong};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

/// Why a line could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ConnectionError {
    #[error(transparent)]
    Io(#[from] io::Error),
    #[error(transparent)]
    LineTooLong(#[from] LineTooLong),
    /// The peer closed the socket with part of a line unsent.
    #[error("connection closed in the middle of a line ({0})")]
    ClosedMidLine(String),
}

/// A stream of BCVTB lines over any byte stream (a TCP socket in production,
/// an in-memory pipe in tests and benchmarks).
#[derive(Debug)]
pub struct Connection<S> {
    stream: S,
    buffer: BytesMut,
    max_line: usize,
}

impl<S: AsyncRead + AsyncWrite + Unpin> Connection<S> {
    pub fn new(stream: S, max_line: usize) -> Connection<S> {
        Connection { stream, buffer: BytesMut::with_capacity(4096), max_line }
    }

    /// The next line without its `\n`; `Ok(None)` when the peer closed the
    /// socket cleanly between lines.
    pub async fn read_line(&mut self) -> Result<Option<Bytes>, ConnectionError> {
        loop {
            if let Some(line) = frame::next_line(&mut self.buffer, self.max_line)? {
                return Ok(Some(line));
            }
            if self.stream.read_buf(&mut self.buffer).await? == 0 {
                return if self.buffer.is_empty() {
                    Ok(None)
                } else {
                    Err(ConnectionError::ClosedMidLine(format!("{} bytes pending", self.buffer.len())))
                };
            }
        }
    }

    /// Writes `bytes` (one or more whole lines) and flushes them.
    pub async fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream.write_all(bytes).await?;
        self.stream.flush().await
    }

    /// Closes the write side, so that the peer reads an end of file.
    pub async fn shutdown(&mut self) -> io::Result<()> {
        self.stream.shutdown().await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn reads_lines_then_none_on_a_clean_close() {
        let (client, server) = tokio::io::duplex(64);
        let mut connection = Connection::new(server, 100);
        let writer = tokio::spawn(async move {
            let mut client = client;
            client.write_all(b"2 1 \n2 0 0 0").await.unwrap();
            client.write_all(b" 0 0 \n").await.unwrap();
        });
        assert_eq!(connection.read_line().await.unwrap().as_deref(), Some(&b"2 1 "[..]));
        assert_eq!(connection.read_line().await.unwrap().as_deref(), Some(&b"2 0 0 0 0 0 "[..]));
        writer.await.unwrap();
        assert!(connection.read_line().await.unwrap().is_none());
    }

    #[tokio::test]
    async fn a_close_mid_line_is_an_error() {
        let (mut client, server) = tokio::io::duplex(64);
        let mut connection = Connection::new(server, 100);
        client.write_all(b"2 0 1").await.unwrap();
        drop(client);
        assert!(matches!(connection.read_line().await, Err(ConnectionError::ClosedMidLine(_))));
    }
}
