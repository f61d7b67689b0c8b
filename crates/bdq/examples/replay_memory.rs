//! Resident memory against stored transitions while learning, for the
//! replay buffer's footprint: Octopus's office layout (42 state values,
//! four branches of 33/9/9/5), storing TRANSITIONS (default 300,000)
//! transitions a day (96) at a time, as training beside EnergyPlus does:
//! made on this thread, then stored, and learnt from on a thread spawned
//! for the day (a learning step every LEARN_EVERY, default 10, transitions).
//! Prints the process's RSS every 50,000. LEARNER=in-turn learns on this
//! thread instead, a step every LEARN_EVERY stores.
//!
//!   cargo run --release -p octopus-bdq --example replay_memory

use octopus_bdq::{Agent, Exploration, Hyperparameters, Transition};

#[path = "../benches/common/mod.rs"]
mod common;

fn resident_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|rest| rest.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

fn main() {
    let env = |name: &str, default: usize| std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default);
    let (total, learn_every) = (env("TRANSITIONS", 300_000), env("LEARN_EVERY", 10));
    let in_turn = std::env::var("LEARNER").is_ok_and(|v| v == "in-turn");
    tch::set_num_threads(1);
    let branches = [33, 9, 9, 5];
    let hp = Hyperparameters {
        trunk: [256, 128],
        branch_hidden: 64,
        learning_starts: 64,
        buffer_capacity: 1_000_000,
        ..Hyperparameters::default()
    };
    let state = 42;
    let mut agent = Agent::new(state, &branches, Exploration::Gaussian, hp).unwrap();
    let baseline = resident_kib();
    println!("transitions,rss_mib,kib_per_transition_above_start");
    const DAY: usize = 96;
    for day in 0..total.div_ceil(DAY) {
        let collected: Vec<Transition> =
            (day * DAY..((day + 1) * DAY).min(total)).map(|i| common::transition(i, state, &branches)).collect();
        let stored = collected.len();
        if in_turn {
            for (k, transition) in collected.into_iter().enumerate() {
                agent.store(transition);
                if agent.replay.len() >= 64 && (day * DAY + k) % learn_every == 0 {
                    agent.learn();
                }
            }
        } else {
            for transition in collected {
                agent.store(transition);
            }
        }
        agent = std::thread::spawn(move || {
            if in_turn {
                return agent;
            }
            if agent.replay.len() >= 64 {
                for _ in 0..stored.div_ceil(learn_every) {
                    agent.learn();
                }
            }
            agent
        })
        .join()
        .unwrap();
        let done = day * DAY + stored;
        if done % 50_000 < DAY || done == total {
            let rss = resident_kib();
            println!("{done},{:.1},{:.3}", rss as f64 / 1024.0, (rss - baseline) as f64 / done as f64);
        }
    }
}
