//! The `octopus` binary as a person runs it.

mod compose;
mod serve;
