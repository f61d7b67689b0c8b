//! Synthetic transitions for the benchmarks and the memory example: the
//! same cheap, deterministic numbers wherever an agent's cost is measured.

use octopus_bdq::Transition;

/// The `i`-th transition of a state of `state` items over `branches`.
pub fn transition(i: usize, state: usize, branches: &[usize]) -> Transition {
    let values: Vec<f32> = (0..state).map(|k| ((i * 7 + k * 3) % 100) as f32 / 100.0).collect();
    Transition {
        next_state: values.iter().map(|v| 1.0 - v).collect(),
        state: values,
        actions: branches.iter().map(|&n| (i % n) as i64).collect(),
        reward: -((i % 10) as f32) / 10.0,
        terminated: false,
        horizon: 1,
    }
}
