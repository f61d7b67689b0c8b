//! Greedy decision latency at batch 1 and one training step at batch 64, on
//! one thread, for the paper's layout (15 state items, 66/33/33/33 levels,
//! a 512-256 trunk and 128-unit branches) and for Octopus's own (21 items
//! with one earlier step, 33/9/9/5 levels, 256-128 and 64). The cost later
//! in training is `examples/learner_cost.rs`'s.

use criterion::{criterion_group, criterion_main, Criterion};
use octopus_bdq::{Agent, Exploration, Hyperparameters};

mod common;
use common::transition;

fn layout(c: &mut Criterion, name: &str, state: usize, branches: &[usize], hp: Hyperparameters) {
    let hp = Hyperparameters { learning_starts: 64, buffer_capacity: 100_000, ..hp };
    let mut agent = Agent::new(state, branches, Exploration::Gaussian, hp).unwrap();
    for i in 0..10_000 {
        agent.replay.push(transition(i, state, branches));
    }
    let probe = transition(3, state, branches).state;
    c.bench_function(&format!("{name} greedy decision, batch 1"), |b| b.iter(|| agent.greedy(&probe)));
    c.bench_function(&format!("{name} training step, batch 64"), |b| b.iter(|| agent.learn()));
}

fn agent(c: &mut Criterion) {
    tch::set_num_threads(1);
    layout(c, "paper", 15, &[66, 33, 33, 33], Hyperparameters::default());
    let ours =
        Hyperparameters { trunk: [256, 128], branch_hidden: 64, learning_rate: 5e-4, ..Hyperparameters::default() };
    layout(c, "ours", 42, &[33, 9, 9, 5], ours);
}

criterion_group!(benches, agent);
criterion_main!(benches);
