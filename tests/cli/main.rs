//! The `octopus` binary as a person runs it (the agent commands' tests are
//! under tests/agents, in octopus-agents).

mod pinning;
mod serve;
mod stalls;
