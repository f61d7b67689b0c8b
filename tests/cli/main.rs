//! The `octopus` binary as a person runs it.

mod serve;
