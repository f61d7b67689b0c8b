//! The agent commands as a person runs them: the shipped agents through
//! the `octopus` binary (which hands them to `octopus-agents`), and the
//! docker-compose sweep's training commands.

mod compose;
mod ensemble;
mod fallback;
mod shipped;
mod transports;
