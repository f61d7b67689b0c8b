//! Decoding one framed line into a [`Message`], one nom function per rule of
//! the grammar in the crate docs.

use std::fmt;

use nom::branch::alt;
use nom::bytes::complete::{tag, take_while1};
use nom::character::complete::{space0, space1};
use nom::combinator::all_consuming;
use nom::sequence::preceded;
use nom::{IResult, Parser};

use crate::message::{ErrorCode, Message, Values};
use crate::PROTOCOL_VERSION;

/// A decoded line: the message, and how many bytes of garbage preceded it.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    pub message: Message,
    /// Bytes skipped before the message started (see "Leading garbage" in
    /// the crate docs); 0 for every well-formed line.
    pub skipped: usize,
}

/// What is wrong with a line that does not decode.
#[derive(Debug, Clone, PartialEq)]
pub enum DecodeErrorKind {
    /// The line holds nothing but white space.
    Empty,
    /// The named field is missing or not of its form at byte `at`.
    Malformed { expected: &'static str, at: usize },
    /// A version other than [`PROTOCOL_VERSION`].
    UnsupportedVersion(i64),
    /// A flag other than 0, 1, -1, -10 or -20.
    UnknownFlag(i64),
    /// The header's counts do not match the number of values on the line.
    CountMismatch { declared: usize, found: usize },
    /// The time stamp (`index` = None) or a double value is NaN or infinite.
    NonFinite { index: Option<usize> },
}

/// A line that is not a valid BCVTB message. Its `Display` quotes the line,
/// truncated, so a log names the offending text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{kind} in {excerpt}")]
pub struct DecodeError {
    pub kind: DecodeErrorKind,
    /// The start of the offending line, escaped and truncated for logs.
    pub excerpt: String,
}

/// How much of an offending line an error quotes.
const EXCERPT_BYTES: usize = 80;

impl DecodeError {
    fn new(kind: DecodeErrorKind, line: &[u8]) -> DecodeError {
        DecodeError { kind, excerpt: excerpt(line) }
    }
}

/// An escaped, truncated rendering of `line` for error messages.
pub(crate) fn excerpt(line: &[u8]) -> String {
    let shown = &line[..line.len().min(EXCERPT_BYTES)];
    let mut text = format!("\"{}\"", shown.escape_ascii());
    if line.len() > EXCERPT_BYTES {
        text.push_str(&format!(" (first {EXCERPT_BYTES} of {} bytes)", line.len()));
    }
    text
}

impl fmt::Display for DecodeErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeErrorKind::Empty => write!(f, "empty line"),
            DecodeErrorKind::Malformed { expected, at } => {
                write!(f, "malformed message: expected {expected} at byte {at}")
            }
            DecodeErrorKind::UnsupportedVersion(v) => {
                write!(f, "protocol version {v} is not supported (only {PROTOCOL_VERSION})")
            }
            DecodeErrorKind::UnknownFlag(flag) => {
                write!(f, "unknown flag {flag} (expected 0, 1, -1, -10 or -20)")
            }
            DecodeErrorKind::CountMismatch { declared, found } => {
                write!(f, "header declares {declared} values but the line has {found}")
            }
            DecodeErrorKind::NonFinite { index: None } => {
                write!(f, "time stamp is not a finite number")
            }
            DecodeErrorKind::NonFinite { index: Some(i) } => {
                write!(f, "value {i} is not a finite number")
            }
        }
    }
}

/// Decodes one line (without its `\n`; a trailing `\r` is allowed).
pub fn decode_line(line: &[u8]) -> Result<Decoded, DecodeError> {
    let trimmed = trim_line_end(line);
    if trimmed.iter().all(u8::is_ascii_whitespace) {
        return Err(DecodeError::new(DecodeErrorKind::Empty, line));
    }
    match message(trimmed) {
        Ok(message) => Ok(Decoded { message, skipped: 0 }),
        Err(kind) => resynchronise(trimmed).ok_or_else(|| DecodeError::new(kind, line)),
    }
}

/// Finds a non-normal message that starts after leading garbage and runs to
/// the end of the line; see "Leading garbage" in the crate docs.
///
/// Only the last [`RESYNC_WINDOW`] bytes are searched: a non-normal message
/// is a few bytes long, and a wider search would make every malformed long
/// line cost time quadratic in its length.
fn resynchronise(line: &[u8]) -> Option<Decoded> {
    let first = line.len().saturating_sub(RESYNC_WINDOW).max(1);
    (first..line.len()).filter(|&start| line[start] == b'2').find_map(|start| {
        #[cfg(test)]
        tests::RESYNC_BYTES.with(|bytes| bytes.set(bytes.get() + line.len() - start));
        match message(&line[start..]) {
            Ok(message) if message.flag() != crate::Flag::Normal => Some(Decoded { message, skipped: start }),
            _ => None,
        }
    })
}

/// How far from the end of a line a message after garbage may start.
const RESYNC_WINDOW: usize = 64;

fn trim_line_end(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// `message = version 1*SP flag [1*SP payload]`, with the surrounding
/// white space of `line`. Returns the kind of error at the first rule that
/// fails, with byte offsets into `line`.
fn message(line: &[u8]) -> Result<Message, DecodeErrorKind> {
    let at = |rest: &[u8]| line.len() - rest.len();
    let malformed = |expected, rest: &[u8]| DecodeErrorKind::Malformed { expected, at: at(rest) };

    let (rest, _) = space0::<_, nom::error::Error<&[u8]>>(line).expect("space0 cannot fail");
    let (rest, version) = version(rest).map_err(|_| malformed("version", rest))?;
    if version != i64::from(PROTOCOL_VERSION) {
        return Err(DecodeErrorKind::UnsupportedVersion(version));
    }
    let (rest, _) = space1(rest).map_err(|_: nom::Err<nom::error::Error<&[u8]>>| malformed("space", rest))?;
    let (rest, flag) = flag(rest).map_err(|_| malformed("flag", rest))?;
    match flag {
        0 => {}
        1 => return end_of_line(rest).map(|_| Message::Finished).map_err(|_| malformed("end of line", rest)),
        code => {
            let code = ErrorCode::from_wire(code).ok_or(DecodeErrorKind::UnknownFlag(code))?;
            return end_of_line(rest).map(|_| Message::Error(code)).map_err(|_| malformed("end of line", rest));
        }
    }

    let (rest, (n_dbl, n_int, n_bool)) = counts(rest).map_err(|_| malformed("three value counts", rest))?;
    let (rest, _) = space1(rest).map_err(|_: nom::Err<nom::error::Error<&[u8]>>| malformed("time", rest))?;
    let (rest, time) = match double(rest) {
        Ok((after, time)) if ends_a_field(after) => (after, time),
        _ => return Err(malformed("time", rest)),
    };
    if !time.is_finite() {
        return Err(DecodeErrorKind::NonFinite { index: None });
    }

    let counts = (n_dbl, n_int, n_bool);
    let values = match values_in_place(rest, time, counts) {
        Some(values) => values,
        None => values_by_fields(line, rest, time, counts)?,
    };
    Ok(Message::Normal(values))
}

/// `*(1*SP value) *SP` split into fields first, then each field read as
/// what the counts make it: slower than [`values_in_place`], and it names
/// the first thing wrong (the count before the fields' forms), with byte
/// offsets into `line`.
fn values_by_fields(
    line: &[u8],
    values: &[u8],
    time: f64,
    (n_dbl, n_int, n_bool): (usize, usize, usize),
) -> Result<Values, DecodeErrorKind> {
    let at = |rest: &[u8]| line.len() - rest.len();
    let malformed = |expected, rest: &[u8]| DecodeErrorKind::Malformed { expected, at: at(rest) };
    let (rest, fields) = fields(values).map_err(|_| malformed("values separated by spaces", values))?;
    let declared = n_dbl.saturating_add(n_int).saturating_add(n_bool);
    if fields.len() != declared {
        return Err(DecodeErrorKind::CountMismatch { declared, found: fields.len() });
    }
    assert!(rest.is_empty(), "the values parser stops only at the end of the line");

    let mut doubles = Vec::with_capacity(n_dbl);
    for (index, field) in fields[..n_dbl].iter().enumerate() {
        let value = all_consuming(double)
            .parse(field)
            .map(|(_, v)| v)
            .map_err(|_| malformed("double", field_rest(line, field)))?;
        if !value.is_finite() {
            return Err(DecodeErrorKind::NonFinite { index: Some(index) });
        }
        doubles.push(value);
    }
    let integers = fields[n_dbl..n_dbl + n_int]
        .iter()
        .map(|field| {
            all_consuming(integer)
                .parse(field)
                .map(|(_, v)| v)
                .map_err(|_| malformed("integer", field_rest(line, field)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let booleans = fields[n_dbl + n_int..]
        .iter()
        .map(|field| {
            all_consuming(boolean)
                .parse(field)
                .map(|(_, v)| v)
                .map_err(|_| malformed("boolean", field_rest(line, field)))
        })
        .collect::<Result<Vec<_>, _>>()?;

    Ok(Values::with_all(time, doubles, integers, booleans).expect("every double was checked to be finite"))
}

/// `n-dbl (1*SP double) n-int (1*SP integer) n-bool (1*SP boolean) *SP`
/// read where the values stand, each number scanned once: the path every
/// well-formed line takes. None for any line it does not accept whole,
/// which `message` then splits into fields to name what is wrong.
fn values_in_place(input: &[u8], time: f64, (n_dbl, n_int, n_bool): (usize, usize, usize)) -> Option<Values> {
    // The counts are the peer's word: no more room than the line can fill.
    let room = |n: usize| n.min(input.len() / 2);
    let mut rest = input;
    let mut doubles = Vec::with_capacity(room(n_dbl));
    for _ in 0..n_dbl {
        let (after, value) = preceded(space1, double).parse(rest).ok()?;
        if !value.is_finite() {
            return None;
        }
        doubles.push(value);
        rest = after;
    }
    let mut integers = Vec::with_capacity(room(n_int));
    for _ in 0..n_int {
        let (after, value) = preceded(space1, integer).parse(rest).ok()?;
        integers.push(value);
        rest = after;
    }
    let mut booleans = Vec::with_capacity(room(n_bool));
    for _ in 0..n_bool {
        let (after, value) = preceded(space1, boolean).parse(rest).ok()?;
        booleans.push(value);
        rest = after;
    }
    // A value glued to more characters leaves them where the next space or
    // the end of the line should be, so a glued field fails here or at the
    // next field's space.
    end_of_line(rest).ok()?;
    Values::with_all(time, doubles, integers, booleans).ok()
}

/// Whether a field that was just read ends here: at a space, a tab or the
/// end of the line, not glued to more characters.
fn ends_a_field(rest: &[u8]) -> bool {
    rest.first().is_none_or(|&b| b == b' ' || b == b'\t')
}

/// The suffix of `line` that starts at `field`, for an error offset.
fn field_rest<'a>(line: &'a [u8], field: &[u8]) -> &'a [u8] {
    let start = field.as_ptr() as usize - line.as_ptr() as usize;
    &line[start..]
}

/// `version = 1*DIGIT` (only "2" is accepted afterwards).
fn version(input: &[u8]) -> IResult<&[u8], i64> {
    nom::character::complete::i64(input)
}

/// `flag = "0" / "1" / "-1" / "-10" / "-20"` (any integer is read here, so
/// that an unknown flag gets its own error).
fn flag(input: &[u8]) -> IResult<&[u8], i64> {
    nom::character::complete::i64(input)
}

/// `n-dbl 1*SP n-int 1*SP n-bool`, each `1*DIGIT`, after a separating space.
fn counts(input: &[u8]) -> IResult<&[u8], (usize, usize, usize)> {
    let (input, _) = space1(input)?;
    let (input, n_dbl) = count(input)?;
    let (input, _) = space1(input)?;
    let (input, n_int) = count(input)?;
    let (input, _) = space1(input)?;
    let (input, n_bool) = count(input)?;
    Ok((input, (n_dbl, n_int, n_bool)))
}

/// `count = 1*DIGIT`
fn count(input: &[u8]) -> IResult<&[u8], usize> {
    nom::character::complete::usize(input)
}

/// `double = ["-" / "+"] (mantissa [("e" / "E") ["-" / "+"] 1*DIGIT] / "inf" / "infinity" / "nan")`
///
/// Recognised and converted in one pass by `fast-float2` (Lemire's
/// algorithm, correctly rounded like the standard library's parse: the
/// decimal string maps to the nearest double exactly). The non-finite
/// spellings C's `printf` writes, in either case, and overflowing decimals
/// are read here so that the caller refuses them with their own error.
fn double(input: &[u8]) -> IResult<&[u8], f64> {
    match fast_float2::parse_partial::<f64, _>(input) {
        Ok((value, used)) => Ok((&input[used..], value)),
        Err(_) => Err(nom::Err::Error(nom::error::Error::new(input, nom::error::ErrorKind::Float))),
    }
}

/// `integer = ["-"] 1*DIGIT`
fn integer(input: &[u8]) -> IResult<&[u8], i32> {
    nom::character::complete::i32(input)
}

/// `boolean = "0" / "1"`
fn boolean(input: &[u8]) -> IResult<&[u8], bool> {
    alt((tag("0").map(|_| false), tag("1").map(|_| true))).parse(input)
}

/// `*(1*SP value) *SP`: the remaining fields, split on spaces, up to the
/// end of the line.
fn fields(input: &[u8]) -> IResult<&[u8], Vec<&[u8]>> {
    let (input, fields) = nom::multi::many0(|i| {
        let (i, _) = space1(i)?;
        take_while1(|b: u8| !b.is_ascii_whitespace())(i)
    })
    .parse(input)?;
    let (input, ()) = end_of_line(input)?;
    Ok((input, fields))
}

/// `*SP` and nothing else up to the end of the line.
fn end_of_line(input: &[u8]) -> IResult<&[u8], ()> {
    let (input, _) = all_consuming(space0).parse(input)?;
    Ok((input, ()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{encode, Flag};
    use bytes::BytesMut;
    use proptest::prelude::*;

    fn kind(line: &str) -> DecodeErrorKind {
        decode_line(line.as_bytes()).unwrap_err().kind
    }

    #[test]
    fn decodes_what_energyplus_writes() {
        let line =
            b"2 0 3 0 0 9.000000000000000e+02 -1.725000000000000e+01  2.100000000000000e+01 0.000000000000000e+00 ";
        let decoded = decode_line(line).unwrap();
        assert_eq!(decoded.skipped, 0);
        let values = decoded.message.values().unwrap();
        assert_eq!(values.time(), 900.0);
        assert_eq!(values.doubles(), &[-17.25, 21.0, 0.0]);
    }

    #[test]
    fn decodes_flags_without_payload() {
        let cases: &[(&str, Flag)] = &[
            ("2 1 ", Flag::Finished),
            ("2 1", Flag::Finished),
            ("  2   1  \r", Flag::Finished),
            ("2 -1 ", Flag::Error(ErrorCode::Terminated)),
            ("2 -10 ", Flag::Error(ErrorCode::Initialization)),
            ("2 -20 ", Flag::Error(ErrorCode::TimeIntegration)),
        ];
        for (line, flag) in cases {
            assert_eq!(decode_line(line.as_bytes()).unwrap().message.flag(), *flag, "{line:?}");
        }
    }

    #[test]
    fn rejects_bad_lines_with_the_right_kind() {
        let malformed = |expected, at| DecodeErrorKind::Malformed { expected, at };
        let cases: &[(&str, DecodeErrorKind)] = &[
            ("", DecodeErrorKind::Empty),
            ("   ", DecodeErrorKind::Empty),
            ("x 0 1 0 0 0 1", malformed("version", 0)),
            ("3 0 1 0 0 0 1", DecodeErrorKind::UnsupportedVersion(3)),
            ("2 x", malformed("flag", 2)),
            ("2 7 ", DecodeErrorKind::UnknownFlag(7)),
            ("2 -2 ", DecodeErrorKind::UnknownFlag(-2)),
            ("2 1 0 0 0", malformed("end of line", 3)),
            ("2 0 1 0", malformed("three value counts", 3)),
            ("2 0 1 0 0", malformed("time", 9)),
            ("2 0 1 0 0 1e 5", malformed("time", 10)),
            ("2 0 1 0 0 0x10 5", malformed("time", 10)),
            ("2 0 2 0 0 0 1.0", DecodeErrorKind::CountMismatch { declared: 2, found: 1 }),
            ("2 0 1 0 0 0 1.0 2.0", DecodeErrorKind::CountMismatch { declared: 1, found: 2 }),
            ("2 0 1 0 0 0 abc", malformed("double", 12)),
            ("2 0 1 0 0 0 1.0x", malformed("double", 12)),
            ("2 0 2 0 0 0 1 nan", DecodeErrorKind::NonFinite { index: Some(1) }),
            ("2 0 1 0 0 0 -inf", DecodeErrorKind::NonFinite { index: Some(0) }),
            ("2 0 1 0 0 0 1e400", DecodeErrorKind::NonFinite { index: Some(0) }),
            ("2 0 1 0 0 nan 1", DecodeErrorKind::NonFinite { index: None }),
            ("2 0 0 1 0 0 1.5", malformed("integer", 12)),
            ("2 0 0 0 1 0 2", malformed("boolean", 12)),
            ("2 0 18446744073709551615 0 0 0 1", DecodeErrorKind::CountMismatch { declared: usize::MAX, found: 1 }),
            ("junk 2 0 1 0 0 0 1", malformed("version", 0)),
        ];
        for (line, expected) in cases {
            assert_eq!(&kind(line), expected, "{line:?}");
        }
    }

    #[test]
    fn regression_finds_an_error_flag_glued_to_garbage() {
        // Recorded from EnergyPlus 25.2 when variables.cfg failed validation:
        // the garbage runs straight into the message, with no separator.
        let decoded = decode_line(b"l7\xd1GlU2 -10 ").unwrap();
        assert_eq!(decoded.message, Message::Error(ErrorCode::Initialization));
        assert_eq!(decoded.skipped, 6);
    }

    #[test]
    fn finds_an_error_flag_after_garbage() {
        let mut line = vec![0x80, 0x00, 0x12, b'7', 0xff];
        line.extend_from_slice(b"2 -10 ");
        let decoded = decode_line(&line).unwrap();
        assert_eq!(decoded.message, Message::Error(ErrorCode::Initialization));
        assert_eq!(decoded.skipped, 5);
    }

    thread_local! {
        /// Bytes handed to the message parser while resynchronising: the
        /// work a malformed line costs.
        pub(super) static RESYNC_BYTES: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    }

    #[test]
    fn regression_a_long_malformed_line_is_refused_in_linear_time() {
        // Resynchronising at every "2" of a long malformed line cost work
        // quadratic in its length; the search is now bounded to the last
        // RESYNC_WINDOW bytes. Every attempt on this line parses a normal
        // header and reads on to the end of the line before it fails.
        let line = b"2 0 0 0 0 0 ".repeat(5000);
        RESYNC_BYTES.with(|bytes| bytes.set(0));
        assert!(decode_line(&line).is_err());
        let work = RESYNC_BYTES.with(|bytes| bytes.get());
        assert!(work > 0, "the line was resynchronised");
        assert!(work <= RESYNC_WINDOW * RESYNC_WINDOW, "{work} bytes parsed for a {}-byte line", line.len());
        let line = b"2 ".repeat(32 * 1024);
        assert!(decode_line(&line).is_err());
        let mut glued = b"x".repeat(10_000);
        glued.extend_from_slice(b"2 -20 ");
        assert_eq!(decode_line(&glued).unwrap().message, Message::Error(ErrorCode::TimeIntegration));
    }

    #[test]
    fn regression_data_after_garbage_is_still_malformed() {
        // Garbage is tolerated only before a non-normal flag: a data line
        // with junk in front must not be quietly accepted.
        let mut line = vec![0x80, 0x00];
        line.extend_from_slice(b"2 0 1 0 0 0 1.0 ");
        assert!(matches!(decode_line(&line).unwrap_err().kind, DecodeErrorKind::Malformed { .. }));
    }

    #[test]
    fn error_text_quotes_a_truncated_escaped_excerpt() {
        let mut line = b"2 0 1 0 0 0 \x01".to_vec();
        line.extend(std::iter::repeat_n(b'9', 200));
        let error = decode_line(&line).unwrap_err();
        let text = error.to_string();
        assert!(text.contains("\\x01"), "{text}");
        assert!(text.contains("(first 80 of 213 bytes)"), "{text}");
    }

    fn finite() -> impl Strategy<Value = f64> {
        any::<f64>().prop_filter("finite", |v| v.is_finite())
    }

    fn any_message() -> impl Strategy<Value = Message> {
        prop_oneof![
            Just(Message::Finished),
            Just(Message::Error(ErrorCode::Terminated)),
            Just(Message::Error(ErrorCode::Initialization)),
            Just(Message::Error(ErrorCode::TimeIntegration)),
            (
                finite(),
                proptest::collection::vec(finite(), 0..40),
                proptest::collection::vec(any::<i32>(), 0..4),
                proptest::collection::vec(any::<bool>(), 0..4),
            )
                .prop_map(|(t, d, i, b)| Message::Normal(Values::with_all(t, d, i, b).unwrap())),
        ]
    }

    proptest! {
        #[test]
        fn encode_then_decode_is_exact(message in any_message()) {
            let mut out = BytesMut::new();
            encode(&message, &mut out);
            prop_assert_eq!(out.last(), Some(&b'\n'));
            let decoded = decode_line(&out[..out.len() - 1]).unwrap();
            prop_assert_eq!(decoded.skipped, 0);
            // Bit-for-bit: -0.0 must stay -0.0.
            if let (Message::Normal(a), Message::Normal(b)) = (&message, &decoded.message) {
                let bits = |v: &Values| v.doubles().iter().map(|d| d.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(a), bits(b));
                prop_assert_eq!(a.time().to_bits(), b.time().to_bits());
            }
            prop_assert_eq!(decoded.message, message);
        }

        #[test]
        fn both_ways_of_reading_the_values_agree(
            doubles in proptest::collection::vec(
                prop_oneof![12 => finite().prop_map(|v| format!("{v:e}")), 1 => "[-+0-9.eEinaf]{1,6}|1e400"], 0..6),
            integers in proptest::collection::vec(prop_oneof![12 => any::<i32>().prop_map(|v| v.to_string()), 1 => "[-+0-9x]{1,4}"], 0..3),
            booleans in proptest::collection::vec("[01]|[012]{2}", 0..3),
            separators in proptest::collection::vec(prop_oneof![8 => "[ \t]{1,2}", 1 => Just("\x0c".to_owned()), 1 => Just(String::new())], 12),
            miscount in prop_oneof![6 => Just((0i64, 0i64)), 1 => (-1i64..=1, -1i64..=1)],
            trailing in "[ ]{0,2}",
        ) {
            let mut input = String::new();
            for (token, separator) in doubles.iter().chain(&integers).chain(&booleans).zip(&separators) {
                input.push_str(separator);
                input.push_str(token);
            }
            input.push_str(&trailing);
            let input = input.as_bytes();
            let shifted = |n: usize, by: i64| (n as i64 + by).max(0) as usize;
            let counts = (shifted(doubles.len(), miscount.0), shifted(integers.len(), miscount.1), booleans.len());
            let in_place = values_in_place(input, 900.0, counts);
            let by_fields = values_by_fields(input, input, 900.0, counts);
            prop_assert_eq!(in_place.as_ref(), by_fields.as_ref().ok(), "{:?} {:?}", input.escape_ascii().to_string(), counts);
        }

        #[test]
        fn decoding_arbitrary_bytes_never_panics(line in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = decode_line(&line);
        }
    }
}
