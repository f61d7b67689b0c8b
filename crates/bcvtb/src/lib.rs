//! Sans-IO codec for the BCVTB socket protocol, version 2, as spoken by
//! EnergyPlus's `ExternalInterface`.
//!
//! This crate turns bytes into [`Message`]s and back. It knows nothing of
//! sockets, tokio or the agent: the connection that owns a socket feeds its
//! read buffer to [`frame::next_line`] and the line to [`decode_line`], and
//! writes what [`encode`] appends.
//!
//! # Grammar
//!
//! A message is one ASCII line. Fields are separated by one or more spaces
//! (the reference client pads numbers with `%20.15e` and writes a space after
//! every field, so a line ends in a space before its `\n`).
//!
//! ```text
//! line      = *SP message *SP [CR] LF
//! message   = version 1*SP flag [1*SP payload]   ; payload only when flag = 0
//! version   = "2"
//! flag      = "0" / "1" / "-1" / "-10" / "-20"
//! payload   = n-dbl 1*SP n-int 1*SP n-bool 1*SP time *(1*SP value)
//! n-dbl     = 1*DIGIT                            ; likewise n-int, n-bool
//! time      = double                             ; seconds since the run period's start
//! value     = double / integer / boolean         ; n-dbl doubles, then n-int integers, then n-bool booleans
//! double    = ["-" / "+"] mantissa [("e" / "E") ["-" / "+"] 1*DIGIT]
//!             ; "inf", "infinity" and "nan" are read, then refused as non-finite
//! integer   = ["-"] 1*DIGIT
//! boolean   = "0" / "1"
//! ```
//!
//! Flag 0 is a normal exchange, flag 1 the end of the simulation, and the
//! negative flags are errors ([`ErrorCode`]). Non-finite doubles never appear
//! in a valid message: they are rejected on decode and cannot be constructed.
//!
//! # Leading garbage
//!
//! EnergyPlus sends an error flag that precedes the first data exchange from
//! an uninitialised buffer, so bytes of garbage come before `2 -10 `, glued
//! to it (`l7\xd1GlU2 -10 ` was recorded from EnergyPlus 25.2). The
//! decoder therefore accepts a non-normal message (flag ≠ 0) that starts
//! anywhere in the line, as long as it runs cleanly to the line's end, and
//! reports how many bytes it skipped. A normal message must start the line:
//! a data line with garbage in front is malformed.

pub mod config;
pub mod frame;
mod message;
mod parse;

pub use message::{encode, ErrorCode, Flag, InvalidMessage, Message, Values};
pub use parse::{decode_line, DecodeError, DecodeErrorKind, Decoded};

/// The only protocol version this crate speaks; EnergyPlus 8.x to 25.x use it.
pub const PROTOCOL_VERSION: i32 = 2;
