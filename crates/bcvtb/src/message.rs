use std::fmt::{self, Write as _};

use bytes::{BufMut, BytesMut};

use crate::PROTOCOL_VERSION;

/// Why a [`Values`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidMessage {
    /// The time stamp is NaN or infinite.
    #[error("time stamp {0} is not finite")]
    NonFiniteTime(f64),
    /// A double value is NaN or infinite; EnergyPlus accepts NaN and crashes later.
    #[error("value {index} is {value}, not a finite number")]
    NonFiniteValue { index: usize, value: f64 },
}

/// The error codes EnergyPlus and BCVTB send as negative flags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// `-1`: the simulation terminated with an error.
    Terminated,
    /// `-10`: the simulation failed during initialisation.
    Initialization,
    /// `-20`: the simulation failed during time integration.
    TimeIntegration,
}

impl ErrorCode {
    pub fn wire_value(self) -> i32 {
        match self {
            ErrorCode::Terminated => -1,
            ErrorCode::Initialization => -10,
            ErrorCode::TimeIntegration => -20,
        }
    }

    pub fn from_wire(value: i64) -> Option<ErrorCode> {
        match value {
            -1 => Some(ErrorCode::Terminated),
            -10 => Some(ErrorCode::Initialization),
            -20 => Some(ErrorCode::TimeIntegration),
            _ => None,
        }
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self {
            ErrorCode::Terminated => "terminated with an error",
            ErrorCode::Initialization => "failed during initialisation",
            ErrorCode::TimeIntegration => "failed during time integration",
        };
        write!(f, "{what} (flag {})", self.wire_value())
    }
}

/// A message's flag, without its values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Flag {
    Normal,
    Finished,
    Error(ErrorCode),
}

impl Flag {
    pub fn wire_value(self) -> i32 {
        match self {
            Flag::Normal => 0,
            Flag::Finished => 1,
            Flag::Error(code) => code.wire_value(),
        }
    }
}

/// The payload of a normal message: a time stamp and the exchanged values,
/// all finite. Built only through [`Values::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    time: f64,
    doubles: Vec<f64>,
    integers: Vec<i32>,
    booleans: Vec<bool>,
}

impl Values {
    /// Values of a normal exchange; every double and the time must be finite.
    pub fn new(time: f64, doubles: Vec<f64>) -> Result<Values, InvalidMessage> {
        Values::with_all(time, doubles, Vec::new(), Vec::new())
    }

    /// Like [`Values::new`], with the integer and boolean channels BCVTB also
    /// defines (EnergyPlus leaves both empty).
    pub fn with_all(
        time: f64,
        doubles: Vec<f64>,
        integers: Vec<i32>,
        booleans: Vec<bool>,
    ) -> Result<Values, InvalidMessage> {
        if !time.is_finite() {
            return Err(InvalidMessage::NonFiniteTime(time));
        }
        if let Some((index, &value)) = doubles.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(InvalidMessage::NonFiniteValue { index, value });
        }
        Ok(Values { time, doubles, integers, booleans })
    }

    /// Seconds since the start of the run period.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn doubles(&self) -> &[f64] {
        &self.doubles
    }

    pub fn integers(&self) -> &[i32] {
        &self.integers
    }

    pub fn booleans(&self) -> &[bool] {
        &self.booleans
    }
}

/// One BCVTB message. Only a normal message carries values.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    Normal(Values),
    Finished,
    Error(ErrorCode),
}

impl Message {
    pub fn flag(&self) -> Flag {
        match self {
            Message::Normal(_) => Flag::Normal,
            Message::Finished => Flag::Finished,
            Message::Error(code) => Flag::Error(*code),
        }
    }

    pub fn values(&self) -> Option<&Values> {
        match self {
            Message::Normal(values) => Some(values),
            _ => None,
        }
    }
}

/// Appends `message` to `out` as one line, `\n` included.
///
/// Doubles are written in the shortest decimal form that parses back to the
/// same bit pattern, in C's exponent notation (`2.1e+01`). The reference
/// client writes `%20.15e`, sixteen significant digits, which loses the last
/// bit of some doubles; the shortest round-trip form is exact for every
/// finite double and EnergyPlus's `strtod` reads it the same way. Every field
/// is followed by a space, as the reference client does.
pub fn encode(message: &Message, out: &mut BytesMut) {
    push_field(out, format_args!("{PROTOCOL_VERSION}"));
    push_field(out, format_args!("{}", message.flag().wire_value()));
    if let Message::Normal(values) = message {
        push_field(out, format_args!("{}", values.doubles.len()));
        push_field(out, format_args!("{}", values.integers.len()));
        push_field(out, format_args!("{}", values.booleans.len()));
        push_double(out, values.time);
        for &value in &values.doubles {
            push_double(out, value);
        }
        for &value in &values.integers {
            push_field(out, format_args!("{value}"));
        }
        for &value in &values.booleans {
            push_field(out, format_args!("{}", u8::from(value)));
        }
    }
    out.put_u8(b'\n');
}

fn push_field(out: &mut BytesMut, field: fmt::Arguments<'_>) {
    // Writing into a BytesMut cannot fail: it grows.
    let _ = out.write_fmt(field);
    out.put_u8(b' ');
}

/// Writes `value` and a space, in C's exponent notation with the shortest
/// digits that read back to the same double: `2.1e+01`, `-5e-01`, `0e+00`.
///
/// The digits come from `ryu` (the shortest round trip, as Rust's `{:e}`,
/// faster; this runs for every value of every reply; where two shortest
/// forms are equally near, the two may end on different digits). `ryu`
/// writes plain decimals for moderate exponents (`21.0`, `0.001`), so the
/// digits and the exponent are read back out of its text. C readers accept
/// a bare exponent too, but the sign and two digits keep the line in the
/// form every BCVTB peer writes and expects.
fn push_double(out: &mut BytesMut, value: f64) {
    let mut buffer = ryu::Buffer::new();
    let text = buffer.format_finite(value).as_bytes();
    let (negative, unsigned) = match text.strip_prefix(b"-") {
        Some(unsigned) => (true, unsigned),
        None => (false, text),
    };
    let (mantissa, mut exponent) = match unsigned.iter().position(|&b| b == b'e') {
        Some(e) => (&unsigned[..e], parse_exponent(&unsigned[e + 1..])),
        None => (unsigned, 0),
    };
    let point = mantissa.iter().position(|&b| b == b'.').unwrap_or(mantissa.len());
    exponent += point as i32 - 1;
    // At most 17 significant digits; ryu's whole text is at most 24 bytes.
    let mut digits = [0u8; 24];
    let mut count = 0;
    for &digit in mantissa.iter().filter(|&&b| b != b'.') {
        if count == 0 && digit == b'0' {
            exponent -= 1;
            continue;
        }
        digits[count] = digit;
        count += 1;
    }
    let significant = &digits[..digits[..count].iter().rposition(|&d| d != b'0').map_or(0, |last| last + 1)];
    if negative {
        out.put_u8(b'-');
    }
    let Some((first, rest)) = significant.split_first() else {
        out.put_slice(b"0e+00 ");
        return;
    };
    out.put_u8(*first);
    if !rest.is_empty() {
        out.put_u8(b'.');
        out.put_slice(rest);
    }
    out.put_slice(if exponent < 0 { b"e-" } else { b"e+" });
    let magnitude = exponent.unsigned_abs();
    if magnitude >= 100 {
        out.put_u8(b'0' + (magnitude / 100) as u8);
    }
    out.put_slice(&[b'0' + (magnitude / 10 % 10) as u8, b'0' + (magnitude % 10) as u8, b' ']);
}

/// ryu's exponent: an optional `-` and one to three digits. Read by hand,
/// as the exponent is written by hand above: through `str::parse` and
/// `write!` the encode of a 24-value line took 2.2–3.3 µs against 1.6 µs.
fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.strip_prefix(b"-") {
        Some(digits) => (-1, digits),
        None => (1, text),
    };
    sign * digits.iter().fold(0, |n, &d| n * 10 + i32::from(d - b'0'))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn encoded(message: &Message) -> String {
        let mut out = BytesMut::new();
        encode(message, &mut out);
        String::from_utf8(out.to_vec()).unwrap()
    }

    #[test]
    fn encodes_each_flag_as_the_reference_client_does() {
        let cases: &[(Message, &str)] = &[
            (Message::Finished, "2 1 \n"),
            (Message::Error(ErrorCode::Terminated), "2 -1 \n"),
            (Message::Error(ErrorCode::Initialization), "2 -10 \n"),
            (Message::Error(ErrorCode::TimeIntegration), "2 -20 \n"),
            (Message::Normal(Values::new(900.0, vec![21.0, -0.5]).unwrap()), "2 0 2 0 0 9e+02 2.1e+01 -5e-01 \n"),
            (Message::Normal(Values::new(0.0, vec![]).unwrap()), "2 0 0 0 0 0e+00 \n"),
            (
                Message::Normal(Values::with_all(1.5, vec![1e-300], vec![-3], vec![true, false]).unwrap()),
                "2 0 1 1 2 1.5e+00 1e-300 -3 1 0 \n",
            ),
        ];
        for (message, expected) in cases {
            assert_eq!(encoded(message), *expected, "{message:?}");
        }
    }

    #[test]
    fn values_refuse_non_finite_numbers() {
        assert!(matches!(Values::new(f64::NAN, vec![]), Err(InvalidMessage::NonFiniteTime(_))));
        assert!(matches!(
            Values::new(0.0, vec![1.0, f64::INFINITY]),
            Err(InvalidMessage::NonFiniteValue { index: 1, .. })
        ));
        assert!(matches!(Values::new(0.0, vec![f64::NAN]), Err(InvalidMessage::NonFiniteValue { index: 0, .. })));
    }

    use proptest::strategy::Strategy;

    /// The form `push_double` had before it used ryu: Rust's shortest `{:e}`
    /// with the exponent rewritten to a sign and at least two digits.
    fn exponent_form_of_std(value: f64) -> String {
        let text = format!("{value:e}");
        let (mantissa, exponent) = text.split_once('e').unwrap();
        let exponent: i32 = exponent.parse().unwrap();
        format!("{mantissa}e{}{:02} ", if exponent < 0 { '-' } else { '+' }, exponent.unsigned_abs())
    }

    proptest::proptest! {
        /// Where two shortest forms are equally near the double (a tie),
        /// ryu and Rust may end on different digits: -1430492108900579.25
        /// is `-1.4304921089005792e+15` from one and `…793e+15` from the
        /// other. Both read back to the same double, so beside the exact
        /// round trip the test asks for Rust's digit count and exponent.
        #[test]
        fn doubles_are_written_in_rusts_shortest_exponent_form(value in proptest::prop_oneof![
            proptest::prelude::any::<u64>().prop_map(f64::from_bits),
            -1e6..1e6f64,
            (-100_000i64..100_000).prop_map(|n| n as f64 / 1024.0),
        ]) {
            proptest::prop_assume!(value.is_finite());
            let mut line = BytesMut::new();
            push_double(&mut line, value);
            let ours = String::from_utf8(line.to_vec()).unwrap();
            let rusts = exponent_form_of_std(value);
            let split = |text: &str| {
                let (mantissa, exponent) = text.trim_end().split_once('e').unwrap();
                (mantissa.chars().filter(char::is_ascii_digit).count(), exponent.to_owned())
            };
            proptest::prop_assert_eq!(split(&ours), split(&rusts), "{} against {}", ours, rusts);
            proptest::prop_assert_eq!(ours.trim_end().parse::<f64>().unwrap().to_bits(), value.to_bits());
            proptest::prop_assert!(ours.ends_with(' '));
        }
    }

    #[test]
    fn doubles_at_the_edges_of_ryus_plain_decimals_keep_the_exponent_form() {
        for value in [
            0.0,
            -0.0,
            1.0,
            21.0,
            0.001,
            1e-5,
            1e-7,
            123456.0,
            1e15,
            1e16,
            1.5e300,
            5e-324,
            f64::MAX,
            -f64::MIN_POSITIVE,
            14.5078125,
            21.1,
            23.3,
            0.25,
            900.0,
            2678400.0,
        ] {
            let mut line = BytesMut::new();
            push_double(&mut line, value);
            assert_eq!(String::from_utf8(line.to_vec()).unwrap(), exponent_form_of_std(value), "{value:?}");
        }
    }
}
