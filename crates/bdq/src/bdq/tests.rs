//! The agents' table and property tests: the dueling aggregation, the
//! targets, Adam against tch's, learning, exploration and the actor.

use std::collections::BTreeMap;

use super::network::layer;
use super::optimiser::{Adam, ADAM_EPSILON};
use super::*;
use rand::SeedableRng;
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

fn tensor(rows: &[&[f32]]) -> Tensor {
    let flat: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
    Tensor::from_slice(&flat).view([rows.len() as i64, rows[0].len() as i64])
}

fn values(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()
}

#[test]
fn dueling_aggregation_subtracts_the_mean_advantage() {
    // V = 2, A = (1, 2, 6): mean 3, so Q = 2 + A − 3 = (0, 1, 5).
    let q = dueling(&tensor(&[&[2.0], &[-1.0]]), &tensor(&[&[1.0, 2.0, 6.0], &[0.0, 0.0, 3.0]]));
    assert_eq!(values(&q), [0.0, 1.0, 5.0, -2.0, -2.0, 1.0]);
}

#[test]
fn the_target_averages_double_q_values_over_branches_or_keeps_each_its_own() {
    // Two branches, one transition. The online network picks action 2
    // in branch 0 and action 0 in branch 1; the target network values
    // those at 4 and 1: y = 1 + 0.5 · (4 + 1) / 2 = 2.25.
    let branches = Branches::new(&[3, 2]);
    let online = tensor(&[&[0.0, 1.0, 9.0, 5.0, 3.0]]);
    let target = tensor(&[&[7.0, 7.0, 4.0, 1.0, 8.0]]);
    let double_q = branches.double_q(&online, &target);
    assert_eq!(values(&double_q), [4.0, 1.0]);
    let (reward, running) = (Tensor::from_slice(&[1.0f32]), Tensor::from_slice(&[0.0f32]));
    let span = |steps: f32| Tensor::from_slice(&[steps]);
    let y = averaged_double_q_target(&reward, &running, 0.5, &span(1.0), &double_q);
    assert_eq!(values(&y), [2.25]);
    // Spanning three steps, it discounts by 0.5³: y = 1 + 0.125 · 2.5.
    let y = averaged_double_q_target(&reward, &running, 0.5, &span(3.0), &double_q);
    assert_eq!(values(&y), [1.3125]);
    // Independent targets: each branch its own double-Q value,
    // y_0 = 1 + 0.5 · 4 = 3 and y_1 = 1 + 0.5 · 1 = 1.5.
    let ys = independent_double_q_targets(&reward, &running, 0.5, &span(1.0), &double_q);
    assert_eq!(values(&ys), [3.0, 1.5]);
}

#[test]
fn branches_side_by_side_compute_as_each_on_its_own() {
    // Branches of 3, 1 and 2 actions.
    let branches = Branches::new(&[3, 1, 2]);
    let advantages = tensor(&[&[1.0, 2.0, 6.0, 4.0, -1.0, 3.0], &[0.0, 5.0, 5.0, 7.0, 2.0, 2.0]]);
    let value = tensor(&[&[2.0], &[-1.0]]);
    let each: Vec<Tensor> = branches.split(&advantages).iter().map(|a| dueling(&value, a)).collect();
    assert_eq!(values(&branches.dueling(&value, &advantages)), values(&Tensor::cat(&each, 1)));
    // The online values pick each branch's best action (ties to the
    // lowest: 5 and 5 in row 1, 2 and 2), the target values value it.
    let target = tensor(&[&[10.0, 11.0, 12.0, 13.0, 14.0, 15.0], &[10.0, 11.0, 12.0, 13.0, 14.0, 15.0]]);
    assert_eq!(values(&branches.double_q(&advantages, &target)), [12.0, 13.0, 15.0, 11.0, 13.0, 14.0]);
}

#[test]
fn a_terminated_transition_does_not_bootstrap_and_a_truncated_one_does() {
    let branches = Branches::new(&[2]);
    let double_q = branches.double_q(&tensor(&[&[0.0, 1.0], &[0.0, 1.0]]), &tensor(&[&[3.0, 10.0], &[3.0, 10.0]]));
    let rewards = Tensor::from_slice(&[-1.0f32, -1.0]);
    // Row 0 terminated, row 1 truncated (the end of a run period).
    let ones = Tensor::from_slice(&[1.0f32, 1.0]);
    let y = averaged_double_q_target(&rewards, &Tensor::from_slice(&[1.0f32, 0.0]), 0.9, &ones, &double_q);
    assert_eq!(values(&y), [-1.0, -1.0 + 0.9 * 10.0]);
}

#[test]
fn our_adam_steps_as_libtorchs_does() {
    use tch::nn::OptimizerConfig;
    let hp = Hyperparameters { learning_rate: 0.05, ..Hyperparameters::default() };
    let ours = nn::VarStore::new(Device::Cpu);
    let layer_a = layer(ours.root() / "l", 3, 2);
    let mut theirs = nn::VarStore::new(Device::Cpu);
    let layer_b = layer(theirs.root() / "l", 3, 2);
    theirs.copy(&ours).unwrap();
    let mut adam = Adam::new(&ours, Device::Cpu);
    let mut reference =
        nn::Adam { beta1: 0.9, beta2: 0.999, wd: 0.0, eps: ADAM_EPSILON, amsgrad: false }.build(&theirs, 0.05).unwrap();
    let x = tensor(&[&[1.0, -2.0, 0.5], &[0.3, 0.1, -1.0]]);
    let y = tensor(&[&[1.0, 0.0], &[-1.0, 2.0]]);
    let mut step_both = |adam: &mut Adam| {
        adam.step(&(layer_a.forward(&x) - &y).square().mean(Kind::Float), &hp);
        reference.zero_grad();
        (layer_b.forward(&x) - &y).square().mean(Kind::Float).backward();
        reference.step();
    };
    let same = |ours: &nn::VarStore, theirs: &nn::VarStore, when: &str| {
        for (name, a) in ours.variables() {
            let b = &theirs.variables()[&name];
            assert!((a - b).abs().max().double_value(&[]) < 1e-6, "{name} differs {when}");
        }
    };
    for _ in 0..5 {
        step_both(&mut adam);
    }
    same(&ours, &theirs, "after five steps");
    // A weight whose storage was replaced (not copied into) is bound
    // to the flat weights again, values kept, and goes on learning.
    let mut weight = ours.variables()["l.weight"].shallow_clone();
    tch::no_grad(|| weight.set_data(&weight.copy()));
    assert!(!adam.weights.bound());
    for _ in 0..3 {
        step_both(&mut adam);
    }
    assert!(adam.weights.bound());
    same(&ours, &theirs, "after a weight's storage was replaced");
}

#[test]
fn regression_subnormal_moments_are_flushed_to_zero() {
    // Guards the learner's slowdown over training: Adam's decaying
    // moments turned subnormal and each operation on them slow.
    flush_subnormals_to_zero();
    let tiny = Tensor::from_slice(&[1e-30f32, 1.0]);
    let product = values(&(&tiny * 1e-10));
    assert_eq!(product[0], 0.0, "1e-40 is subnormal and flushed");
    assert!((product[1] - 1e-10).abs() < 1e-16, "normal values are kept");
}

#[test]
fn weights_are_xavier_uniform_and_biases_zero() {
    let hp = Hyperparameters { trunk: [32, 16], branch_hidden: 8, ..Hyperparameters::default() };
    let agent = Agent::new(10, &[5, 3], Exploration::Gaussian, hp).unwrap();
    let variables = agent.online_store().variables();
    let trunk = &variables["trunk1.weight"];
    let bound = (6.0_f64 / (10.0 + 32.0)).sqrt();
    assert!(trunk.abs().max().double_value(&[]) <= bound);
    assert!(trunk.abs().max().double_value(&[]) > bound * 0.5, "spread over the range");
    assert_eq!(variables["trunk1.bias"].abs().sum(Kind::Float).double_value(&[]), 0.0);
    assert_eq!(agent.q_values(&[0.5; 10]).iter().map(Vec::len).collect::<Vec<_>>(), [5, 3]);
}

/// A network small enough for tests that learn little or nothing.
fn tiny() -> Hyperparameters {
    Hyperparameters { trunk: [8, 8], branch_hidden: 4, ..Hyperparameters::default() }
}

/// One learning step over a buffer that holds one transition (four
/// times, so that a batch of four draws only it), with the TD errors
/// worked out by hand from the networks before the step: a learner that
/// read s' from the wrong slot, ignored the terminal flag or discounted
/// by γ rather than γ^h gives other errors.
#[test]
fn learn_bootstraps_from_the_sampled_next_state_over_its_horizon_unless_terminal() {
    let (state, next_state) = ([0.1f32, 0.2, 0.3], [0.9f32, -0.4, 0.7]);
    let (actions, reward, gamma, horizon) = ([2i64, 1], 0.5f32, 0.9f64, 3u32);
    for terminated in [false, true] {
        let hp = Hyperparameters { batch_size: 4, gamma, learning_starts: 1_000, ..tiny() };
        let mut agent = Agent::new(3, &[5, 4], Exploration::Gaussian, hp).unwrap();
        agent.sync_target();
        for _ in 0..4 {
            agent.store(Transition {
                state: state.to_vec(),
                actions: actions.to_vec(),
                reward,
                next_state: next_state.to_vec(),
                terminated,
                horizon,
            });
        }
        // Online and target agree before the step: the double-Q value of
        // each branch is its largest Q-value at s'.
        let best_next: Vec<f64> = agent
            .q_values(&next_state)
            .iter()
            .map(|branch| branch.iter().copied().fold(f32::MIN, f32::max) as f64)
            .collect();
        let bootstrap = best_next.iter().sum::<f64>() / best_next.len() as f64;
        let target = reward as f64 + if terminated { 0.0 } else { gamma.powi(horizon as i32) * bootstrap };
        let q = agent.q_values(&state);
        let expected: f64 = actions.iter().zip(&q).map(|(&a, branch)| (target - branch[a as usize] as f64).abs()).sum();
        let stats = agent.learn();
        assert!(
            (stats.mean_abs_td - expected).abs() < 1e-5 * expected.max(1.0),
            "terminated {terminated}: Σ|TD| {} against {expected} by hand",
            stats.mean_abs_td
        );
    }
}

#[test]
fn each_branch_picks_its_first_largest_value() {
    let cases: [(&[f32], &[i64], &[usize]); 4] = [
        (&[0.0, 2.0, 1.0], &[3], &[1]),
        (&[1.0, 1.0, 0.5, -1.0, -2.0], &[3, 2], &[0, 0]),
        (&[-3.0, -1.0, 4.0, 4.0], &[2, 2], &[1, 0]),
        (&[7.0], &[1], &[0]),
    ];
    for (flat, sizes, expected) in cases {
        assert_eq!(best_per_branch(flat, sizes), expected, "{flat:?} over {sizes:?}");
    }
}

#[test]
fn summed_advantages_rank_actions_as_the_mean_q_value_does() {
    // What an ensemble's greedy step rests on: within a branch each
    // agent's Q-values and advantages differ by one constant.
    let agents: Vec<Agent> = (0..3)
        .map(|seed| Agent::new(2, &[5, 4], Exploration::EpsilonGreedy, Hyperparameters { seed, ..tiny() }).unwrap())
        .collect();
    for state in [[0.3_f32, -1.2], [2.0, 0.5], [-0.7, 0.1]] {
        let mut sum = vec![0.0; 9];
        let mut mean_q = [vec![0.0; 5], vec![0.0; 4]];
        for agent in &agents {
            sum.iter_mut().zip(agent.advantages(&state)).for_each(|(total, a)| *total += a);
            for (branch, q) in mean_q.iter_mut().zip(agent.q_values(&state)) {
                branch.iter_mut().zip(q).for_each(|(total, q)| *total += q / 3.0);
            }
        }
        let by_q: Vec<usize> = mean_q.iter().map(|q| best_per_branch(q, &[q.len() as i64])[0]).collect();
        assert_eq!(best_per_branch(&sum, &[5, 4]), by_q, "state {state:?}");
    }
}

#[test]
fn a_branch_with_its_own_trunk_does_not_read_the_shared_one() {
    let hp = Hyperparameters { own_trunks: vec![0], ..tiny() };
    let agent = Agent::new(2, &[3, 2], Exploration::EpsilonGreedy, hp).unwrap();
    let names: Vec<String> = agent.online_store().variables().into_keys().collect();
    for name in ["trunk1.weight", "branch0_trunk1.weight", "branch0_trunk2.bias"] {
        assert!(names.contains(&name.to_owned()), "{name} in {names:?}");
    }
    assert!(!names.iter().any(|n| n.starts_with("branch1_trunk")), "{names:?}");
    let state = tensor(&[&[0.4, -0.7]]);
    let before = values(&agent.online.advantages(&state));
    tch::no_grad(|| {
        let _ = agent.online_store().variables()["trunk2.weight"].shallow_clone().fill_(0.5);
    });
    let after = values(&agent.online.advantages(&state));
    assert_eq!(before[..3], after[..3], "branch 0's advantages come from its own trunk");
    assert_ne!(before[3..], after[3..], "branch 1's from the shared one");

    let misnamed = Hyperparameters { own_trunks: vec![2], ..tiny() };
    let error = Agent::new(2, &[3, 2], Exploration::EpsilonGreedy, misnamed).unwrap_err().to_string();
    assert!(error.contains("own_trunks names branch 2, but there are 2 branches"), "{error}");
}

#[test]
fn frozen_weights_stay_as_they_are_while_the_others_learn() {
    let hp = Hyperparameters { batch_size: 4, learning_starts: 4, ..tiny() };
    let mut agent = Agent::new(2, &[3, 2], Exploration::EpsilonGreedy, hp).unwrap();
    let frozen: Vec<String> = ["trunk1.weight", "trunk1.bias", "trunk2.weight", "trunk2.bias", "branch0_out.weight"]
        .map(String::from)
        .to_vec();
    agent.freeze(&frozen).unwrap();
    assert!(agent.freeze(&["trunk3.weight".to_owned()]).is_err(), "an unknown name is refused");
    let weights = |agent: &Agent| -> BTreeMap<String, Vec<f32>> {
        agent
            .online_store()
            .variables()
            .into_iter()
            .map(|(name, t)| (name, Vec::<f32>::try_from(t.flatten(0, -1)).unwrap()))
            .collect()
    };
    let before = weights(&agent);
    for i in 0..12 {
        agent.observe(Transition {
            state: vec![i as f32 / 12.0, 0.5],
            actions: vec![i % 3, i % 2],
            reward: -(i as f32),
            next_state: vec![0.3, 0.2],
            terminated: false,
            horizon: 1,
        });
    }
    assert!(agent.learn_steps > 0);
    let after = weights(&agent);
    for (name, values) in &after {
        let same = values == &before[name];
        assert_eq!(same, frozen.contains(name), "{name}: frozen {}", frozen.contains(name));
    }
}

#[test]
fn gaussian_sigma_anneals_only_when_an_end_is_given() {
    let hp = Hyperparameters { exploration_sigma: 0.2, ..tiny() };
    let constant = Agent::new(2, &[3], Exploration::Gaussian, hp.clone()).unwrap();
    let annealing = Hyperparameters { exploration_sigma_end: Some(0.04), exploration_sigma_steps: 1000, ..hp };
    let mut agent = Agent::new(2, &[3], Exploration::Gaussian, annealing).unwrap();
    assert_eq!(constant.sigma(), 0.2);
    // (environment steps, σ)
    for (steps, sigma) in [(0, 0.2), (500, 0.12), (1000, 0.04), (5000, 0.04)] {
        agent.env_steps = steps;
        assert!((agent.sigma() - sigma).abs() < 1e-12, "{steps} steps: σ {}", agent.sigma());
    }
}

/// The same one-step transition, over and over: for counting updates.
fn transition() -> Transition {
    Transition {
        state: vec![0.5; 2],
        actions: vec![1],
        reward: -1.0,
        next_state: vec![0.5; 2],
        terminated: false,
        horizon: 1,
    }
}

/// A one-branch agent that learns from its 64th transition on, every second step.
fn pacing_agent() -> Agent {
    let hp = Hyperparameters { batch_size: 8, learning_starts: 64, updates_per_step: 0.5, ..tiny() };
    Agent::new(2, &[3], Exploration::Gaussian, hp).unwrap()
}

#[test]
fn regression_a_resumed_run_without_replay_does_not_burst_the_updates_it_missed() {
    let mut agent = pacing_agent();
    let taken: u64 = (0..200).filter_map(|_| agent.observe(transition())).map(|(_, n)| n).sum();
    // From the 64th transition on, one update every second step.
    assert_eq!((agent.learn_steps, taken), (68, 68));
    // The same counters in a fresh process with an empty buffer.
    let mut resumed = pacing_agent();
    (resumed.env_steps, resumed.learn_steps) = (200, 68);
    let per_call: Vec<u64> = (0..164).filter_map(|_| resumed.observe(transition())).map(|(_, n)| n).collect();
    assert!(per_call.iter().all(|&n| n == 1), "{per_call:?}");
    assert_eq!(resumed.learn_steps, 68 + 50);
}

#[test]
fn transitions_stored_a_day_at_a_time_owe_the_updates_of_one_at_a_time() {
    // The learner beside EnergyPlus stores each day's transitions, then
    // takes what they owe; the pace must count from the step that
    // filled the buffer, inside a batch or not.
    let mut one_at_a_time = pacing_agent();
    let mut owed_after = Vec::new();
    for step in 1..=300 {
        one_at_a_time.observe(transition());
        owed_after.push((step, one_at_a_time.learn_steps));
    }
    // (transitions per batch): 1 is the in-turn learner.
    for batch in [1, 7, 64, 96, 300] {
        let mut batched = pacing_agent();
        for (step, expected) in &owed_after {
            batched.store(transition());
            if step % batch == 0 || *step == 300 {
                batched.learn_owed();
                assert_eq!(batched.learn_steps, *expected, "batches of {batch}, after {step} transitions");
            }
        }
    }
    // A buffer full before the batch (a resumed replay) counts from the
    // batch's first transition, as the in-turn learner does.
    let mut resumed = pacing_agent();
    (0..100).for_each(|_| resumed.replay.push(transition()));
    (resumed.env_steps, resumed.learn_steps) = (100, 18);
    (0..10).for_each(|_| resumed.store(transition()));
    resumed.learn_owed();
    assert_eq!(resumed.learn_steps, 18 + 5);
}

#[test]
fn an_actor_acts_as_its_agent_did_when_it_last_caught_up() {
    let hp = Hyperparameters { batch_size: 8, learning_starts: 8, learning_rate: 0.05, ..tiny() };
    let mut agent = Agent::new(2, &[7, 5], Exploration::EpsilonGreedy, hp).unwrap();
    let probes: Vec<[f32; 2]> = (0..20).map(|i| [i as f32 / 10.0 - 1.0, (i % 7) as f32 / 3.0 - 1.0]).collect();
    let mut actor = Actor::of(&agent);
    let greedy = |act: &dyn Fn(&[f32]) -> Vec<usize>| probes.iter().map(|p| act(p)).collect::<Vec<_>>();
    let before = greedy(&|p| agent.greedy(p));
    assert_eq!(greedy(&|p| actor.greedy(p)), before);
    for i in 0..200 {
        agent.observe(Transition {
            state: probes[i % probes.len()].to_vec(),
            actions: vec![(i % 7) as i64, (i % 5) as i64],
            reward: if i % 7 == 3 { 1.0 } else { -1.0 },
            next_state: probes[(i + 1) % probes.len()].to_vec(),
            terminated: true,
            horizon: 1,
        });
        actor.count_step();
    }
    let after = greedy(&|p| agent.greedy(p));
    assert_ne!(after, before, "the agent learnt something");
    assert_eq!(greedy(&|p| actor.greedy(p)), before, "the actor keeps the weights it has");
    assert_eq!(actor.env_steps, agent.env_steps, "but counts the steps, for the exploration schedule");
    actor.catch_up(&agent);
    assert_eq!(greedy(&|p| actor.greedy(p)), after);
    // Exploring with the same noise, the two choose alike too.
    let (mut a, mut b) = (rand::rngs::StdRng::seed_from_u64(9), rand::rngs::StdRng::seed_from_u64(9));
    for probe in &probes {
        assert_eq!(actor.explore(probe, &mut a), agent.explore(probe, &mut b));
    }
}

/// A bandit with several branches: every step is a whole episode
/// (terminated), and the reward is minus the mean normalised distance of
/// each branch's action from its best one, so the best return is 0.
fn learn_bandit(branch_sizes: &[usize], best: &[usize], exploration: Exploration, steps: usize) -> (Agent, f64) {
    let hp = Hyperparameters {
        trunk: [64, 64],
        branch_hidden: 32,
        learning_rate: 1e-3,
        batch_size: 32,
        learning_starts: 64,
        target_update_every: 50,
        buffer_capacity: 10_000,
        epsilon_steps: (steps / 2) as u64,
        seed: 11,
        ..Hyperparameters::default()
    };
    let mut agent = Agent::new(4, branch_sizes, exploration, hp).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let reward = |actions: &[usize]| -> f64 {
        let distance: f64 = actions
            .iter()
            .zip(best)
            .zip(branch_sizes)
            .map(|((&a, &b), &n)| (a as f64 - b as f64).abs() / (n - 1) as f64)
            .sum();
        -distance / best.len() as f64
    };
    let state = [0.2f32, 0.4, 0.6, 0.8];
    for _ in 0..steps {
        let actions = agent.explore(&state, &mut rng);
        agent.observe(Transition {
            state: state.to_vec(),
            actions: actions.iter().map(|&a| a as i64).collect(),
            reward: reward(&actions) as f32,
            next_state: state.to_vec(),
            terminated: true,
            horizon: 1,
        });
    }
    let greedy = agent.greedy(&state);
    let greedy_return = reward(&greedy);
    (agent, greedy_return)
}

#[test]
fn bdq_finds_the_best_joint_action_of_a_branched_bandit() {
    // 11 × 9 × 7 = 693 joint actions; BDQ learns each branch on its own,
    // whether it explores with Gaussian noise or ε-greedy per branch.
    for exploration in [Exploration::Gaussian, Exploration::EpsilonGreedy] {
        let (agent, greedy_return) = learn_bandit(&[11, 9, 7], &[7, 2, 5], exploration, 1500);
        assert!(
            greedy_return >= -0.05,
            "{exploration:?}: greedy return {greedy_return} (optimum 0), greedy {:?}",
            agent.greedy(&[0.2, 0.4, 0.6, 0.8])
        );
    }
}

#[test]
fn epsilon_greedy_explores_each_branch_on_its_own() {
    let hp = Hyperparameters { epsilon_start: 0.5, epsilon_end: 0.5, ..tiny() };
    let agent = Agent::new(2, &[50, 50], Exploration::EpsilonGreedy, hp).unwrap();
    let greedy = agent.greedy(&[0.1, 0.2]);
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut one_branch_only = 0;
    for _ in 0..400 {
        let moved: Vec<bool> = agent.explore(&[0.1, 0.2], &mut rng).iter().zip(&greedy).map(|(a, g)| a != g).collect();
        one_branch_only += usize::from(moved[0] != moved[1]);
    }
    // Independent branches at ε = 0.5 (and 49 of 50 random picks moving):
    // about half the steps move exactly one branch; joint ε-greedy, none.
    assert!((150..250).contains(&one_branch_only), "{one_branch_only} of 400");
}

#[test]
fn epsilon_scale_sets_each_branchs_own_rate() {
    let hp = Hyperparameters { epsilon_start: 0.8, epsilon_end: 0.8, epsilon_scale: Some(vec![1.0, 0.0]), ..tiny() };
    let agent = Agent::new(2, &[50, 50], Exploration::EpsilonGreedy, hp.clone()).unwrap();
    let greedy = agent.greedy(&[0.1, 0.2]);
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut moved = [0; 2];
    for _ in 0..400 {
        for (d, (a, g)) in agent.explore(&[0.1, 0.2], &mut rng).iter().zip(&greedy).enumerate() {
            moved[d] += usize::from(a != g);
        }
    }
    assert!((260..370).contains(&moved[0]), "branch 0 moved {} of 400 times at ε 0.8", moved[0]);
    assert_eq!(moved[1], 0, "branch 1 has ε × 0 and never explores");
    for bad in [vec![1.0], vec![1.0, 1.5]] {
        let hp = Hyperparameters { epsilon_scale: Some(bad.clone()), ..hp.clone() };
        let error = Agent::new(2, &[50, 50], Exploration::EpsilonGreedy, hp).unwrap_err();
        assert!(error.to_string().contains("epsilon_scale"), "{bad:?}: {error}");
    }
}

#[test]
fn ddqn_finds_the_best_action_of_a_single_branch() {
    let (agent, greedy_return) = learn_bandit(&[11], &[3], Exploration::EpsilonGreedy, 1500);
    assert!(
        greedy_return >= -0.05,
        "greedy return {greedy_return} (optimum 0), greedy {:?}",
        agent.greedy(&[0.2, 0.4, 0.6, 0.8])
    );
}
