//! The first framing stage: splitting a byte stream into lines under a
//! maximum length, before [`crate::decode_line`] parses each one.

use bytes::{Buf, Bytes, BytesMut};

/// The longest line accepted by default. EnergyPlus writes about 25 bytes a
/// value; this leaves room for thousands of values.
pub const DEFAULT_MAX_LINE: usize = 64 * 1024;

/// A line longer than the maximum, with no `\n` in sight.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line exceeds {max} bytes without a newline (starts {excerpt})")]
pub struct LineTooLong {
    pub max: usize,
    pub excerpt: String,
}

/// Takes the next complete line (without its `\n`) off the front of `buffer`.
///
/// Returns `Ok(None)` when `buffer` holds no complete line yet; more bytes
/// are needed. A buffer that already holds more than `max_line` bytes
/// without a newline is an error, so a peer cannot make us buffer forever.
pub fn next_line(buffer: &mut BytesMut, max_line: usize) -> Result<Option<Bytes>, LineTooLong> {
    let searched = buffer.len().min(max_line + 1);
    match buffer[..searched].iter().position(|&b| b == b'\n') {
        Some(end) => {
            let line = buffer.split_to(end).freeze();
            buffer.advance(1);
            Ok(Some(line))
        }
        None if buffer.len() > max_line => Err(LineTooLong { max: max_line, excerpt: crate::parse::excerpt(buffer) }),
        None => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_complete_lines_and_keeps_the_rest() {
        let mut buffer = BytesMut::from(&b"2 1 \n2 0 0 0 0 0 \npartial"[..]);
        assert_eq!(next_line(&mut buffer, 100).unwrap().as_deref(), Some(&b"2 1 "[..]));
        assert_eq!(next_line(&mut buffer, 100).unwrap().as_deref(), Some(&b"2 0 0 0 0 0 "[..]));
        assert_eq!(next_line(&mut buffer, 100).unwrap(), None);
        assert_eq!(&buffer[..], b"partial");
    }

    #[test]
    fn a_line_of_exactly_the_maximum_is_accepted() {
        let mut buffer = BytesMut::from(&b"12345\n"[..]);
        assert_eq!(next_line(&mut buffer, 5).unwrap().as_deref(), Some(&b"12345"[..]));
    }

    #[test]
    fn an_over_long_line_is_refused_before_its_newline_arrives() {
        let mut buffer = BytesMut::from(&b"123456"[..]);
        let error = next_line(&mut buffer, 5).unwrap_err();
        assert_eq!(error.max, 5);
        let mut buffer = BytesMut::from(&b"123456\n"[..]);
        assert!(next_line(&mut buffer, 5).is_err());
    }
}
