//! The replay buffer's storage: transitions in flat arrays, one row per
//! slot, grown as the buffer fills.
//!
//! A `Transition` holds three small vectors; a million of them kept as
//! such cost the allocator far more than their bytes (the soak measured
//! about 3.8 kB resident per stored transition while learning, against the
//! half kilobyte it holds). Here a stored transition is its numbers and no
//! allocation of its own, and a sampled batch is copied row by row into the
//! learner's tensors.

use octopus_replay::Slots;

use serde::{Deserialize, Serialize};

/// Transitions of one shape (state size, branch count) in flat arrays.
#[derive(Debug, Clone)]
pub struct TransitionSlots {
    state_size: usize,
    branches: usize,
    states: Vec<f32>,
    next_states: Vec<f32>,
    /// Each branch's action index, `branches` per slot (every branch
    /// has far fewer than 65,536 levels).
    actions: Vec<u16>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    horizons: Vec<u32>,
}

/// The slots a buffer makes room for at once while it fills: a buffer of a
/// million that will hold three hundred thousand reserves no more than it
/// grows into (Vec's doubling leaves the rest untouched, so not resident).
const FIRST_RESERVE: usize = 1 << 12;

impl TransitionSlots {
    pub fn new(state_size: usize, branches: usize) -> TransitionSlots {
        TransitionSlots {
            state_size,
            branches,
            states: Vec::with_capacity(FIRST_RESERVE * state_size),
            next_states: Vec::with_capacity(FIRST_RESERVE * state_size),
            actions: Vec::with_capacity(FIRST_RESERVE * branches),
            rewards: Vec::with_capacity(FIRST_RESERVE),
            terminated: Vec::with_capacity(FIRST_RESERVE),
            horizons: Vec::with_capacity(FIRST_RESERVE),
        }
    }

    pub fn state(&self, index: usize) -> &[f32] {
        &self.states[index * self.state_size..(index + 1) * self.state_size]
    }

    pub fn next_state(&self, index: usize) -> &[f32] {
        &self.next_states[index * self.state_size..(index + 1) * self.state_size]
    }

    pub fn actions(&self, index: usize) -> &[u16] {
        &self.actions[index * self.branches..(index + 1) * self.branches]
    }

    pub fn reward(&self, index: usize) -> f32 {
        self.rewards[index]
    }

    pub fn terminated(&self, index: usize) -> bool {
        self.terminated[index]
    }

    pub fn horizon(&self, index: usize) -> u32 {
        self.horizons[index]
    }

    /// The transition in slot `index`, as it was stored.
    pub fn get(&self, index: usize) -> Transition {
        Transition {
            state: self.state(index).to_vec(),
            actions: self.actions(index).iter().map(|&a| i64::from(a)).collect(),
            reward: self.reward(index),
            next_state: self.next_state(index).to_vec(),
            terminated: self.terminated(index),
            horizon: self.horizon(index),
        }
    }

    /// Every stored transition in slot order (for checkpoints).
    pub fn iter(&self) -> impl Iterator<Item = Transition> + '_ {
        (0..self.len()).map(|index| self.get(index))
    }
}

fn overwrite<T: Copy>(rows: &mut [T], index: usize, width: usize, row: &[T]) {
    rows[index * width..(index + 1) * width].copy_from_slice(row);
}

impl Slots for TransitionSlots {
    type Item = Transition;

    fn len(&self) -> usize {
        self.rewards.len()
    }

    /// Panics on a transition of another shape, or an action index past
    /// `u16`: the agent builds every transition it stores.
    fn put(&mut self, index: usize, transition: Transition) {
        assert!(
            transition.state.len() == self.state_size
                && transition.next_state.len() == self.state_size
                && transition.actions.len() == self.branches,
            "a transition of {} and {} state values and {} actions in a buffer of {} and {}",
            transition.state.len(),
            transition.next_state.len(),
            transition.actions.len(),
            self.state_size,
            self.branches
        );
        let actions: Vec<u16> = transition
            .actions
            .iter()
            .map(|&a| u16::try_from(a).unwrap_or_else(|_| panic!("action index {a} outside 0..65536")))
            .collect();
        if index == self.len() {
            self.states.extend_from_slice(&transition.state);
            self.next_states.extend_from_slice(&transition.next_state);
            self.actions.extend_from_slice(&actions);
            self.rewards.push(transition.reward);
            self.terminated.push(transition.terminated);
            self.horizons.push(transition.horizon);
        } else {
            overwrite(&mut self.states, index, self.state_size, &transition.state);
            overwrite(&mut self.next_states, index, self.state_size, &transition.next_state);
            overwrite(&mut self.actions, index, self.branches, &actions);
            self.rewards[index] = transition.reward;
            self.terminated[index] = transition.terminated;
            self.horizons[index] = transition.horizon;
        }
    }
}

/// One stored experience.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transition {
    pub state: Vec<f32>,
    pub actions: Vec<i64>,
    /// The discounted sum of the `horizon` rewards from `state` on.
    pub reward: f32,
    /// The state `horizon` steps after `state`.
    pub next_state: Vec<f32>,
    /// True only for a real end of the task; a run period's end is a truncation.
    pub terminated: bool,
    /// Steps from `state` to `next_state`: 1, or up to `n_step` (fewer at
    /// the end of a run period). Replay saved before n-step returns holds 1.
    #[serde(default = "one_step")]
    pub horizon: u32,
}

fn one_step() -> u32 {
    1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn transition(i: usize) -> Transition {
        Transition {
            state: vec![i as f32, 0.5],
            actions: vec![i as i64 % 3, 2, 65535],
            reward: -(i as f32),
            next_state: vec![i as f32 + 1.0, -0.5],
            terminated: i % 2 == 1,
            horizon: 1 + i as u32 % 3,
        }
    }

    #[test]
    fn slots_give_back_what_was_put_in_them_filling_and_overwritten() {
        let mut slots = TransitionSlots::new(2, 3);
        for i in 0..4 {
            slots.put(i, transition(i));
        }
        slots.put(1, transition(9));
        let held: Vec<Transition> = slots.iter().collect();
        assert_eq!(held, [transition(0), transition(9), transition(2), transition(3)]);
        assert_eq!((slots.state(1), slots.actions(1), slots.horizon(1)), (&[9.0, 0.5][..], &[0, 2, 65535][..], 1));
    }

    #[test]
    #[should_panic(expected = "a transition of 3 and 2 state values")]
    fn a_transition_of_another_shape_is_refused() {
        let mut slots = TransitionSlots::new(2, 3);
        slots.put(0, Transition { state: vec![0.0; 3], ..transition(0) });
    }
}
