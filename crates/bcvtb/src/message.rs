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
    let mut line = String::with_capacity(64);
    push_field(&mut line, format_args!("{PROTOCOL_VERSION}"));
    push_field(&mut line, format_args!("{}", message.flag().wire_value()));
    if let Message::Normal(values) = message {
        push_field(&mut line, format_args!("{}", values.doubles.len()));
        push_field(&mut line, format_args!("{}", values.integers.len()));
        push_field(&mut line, format_args!("{}", values.booleans.len()));
        push_double(&mut line, values.time);
        for &value in &values.doubles {
            push_double(&mut line, value);
        }
        for &value in &values.integers {
            push_field(&mut line, format_args!("{value}"));
        }
        for &value in &values.booleans {
            push_field(&mut line, format_args!("{}", u8::from(value)));
        }
    }
    line.push('\n');
    out.put_slice(line.as_bytes());
}

fn push_field(line: &mut String, field: fmt::Arguments<'_>) {
    // Writing into a String cannot fail.
    let _ = line.write_fmt(field);
    line.push(' ');
}

fn push_double(line: &mut String, value: f64) {
    // Rust's `{:e}` is the shortest round-trip form, but with a bare exponent
    // ("2.1e1"); C readers accept that too, yet the sign and two digits keep
    // the line in the form every BCVTB peer writes and expects. The exponent
    // is rewritten in place to spare an allocation per value.
    let start = line.len();
    let _ = write!(line, "{value:e}");
    let e = start + line[start..].find('e').expect("`{:e}` always writes an exponent");
    let exponent: i32 = line[e + 1..].parse().expect("`{:e}` writes an integer exponent");
    line.truncate(e + 1);
    line.push(if exponent < 0 { '-' } else { '+' });
    let magnitude = exponent.unsigned_abs();
    if magnitude < 10 {
        line.push('0');
    }
    let _ = write!(line, "{magnitude}");
    line.push(' ');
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
}
