//! Prioritized experience replay (Schaul et al., "Prioritized Experience
//! Replay", ICLR 2016, arXiv 1511.05952), proportional variant, on a
//! sum-tree: sampling and priority updates cost O(log n), not a linear scan.
//!
//! A transition `i` with priority `p_i` is drawn with probability
//! `P(i) = p_i^α / Σ_k p_k^α`, and its loss is weighted by the importance
//! sampling weight `w_i = (N · P(i))^(−β) / max_j w_j`, with β annealed
//! linearly towards 1 over training ([`BetaSchedule`]). New transitions
//! enter at the highest priority seen so far, so that each is replayed at
//! least once soon. The buffer knows nothing of tensors: the agents copy a
//! sampled batch into whatever their learner needs.

use rand::Rng;

/// A binary tree whose leaves hold priorities and whose inner nodes hold the
/// sums of their children; the root is the total.
#[derive(Debug, Clone)]
pub struct SumTree {
    /// Leaves start at `leaves - 1`; `leaves` is `capacity` rounded up to a
    /// power of two so that every inner node has two children.
    nodes: Vec<f64>,
    leaves: usize,
    capacity: usize,
}

impl SumTree {
    pub fn new(capacity: usize) -> SumTree {
        assert!(capacity > 0, "a sum-tree needs room for one leaf");
        let leaves = capacity.next_power_of_two();
        SumTree { nodes: vec![0.0; 2 * leaves - 1], leaves, capacity }
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn total(&self) -> f64 {
        self.nodes[0]
    }

    pub fn get(&self, index: usize) -> f64 {
        self.nodes[self.leaves - 1 + index]
    }

    /// Sets leaf `index` to `value` (≥ 0) and updates the sums above it.
    pub fn set(&mut self, index: usize, value: f64) {
        assert!(index < self.capacity, "leaf {index} of {}", self.capacity);
        assert!(value >= 0.0 && value.is_finite(), "priority {value} must be finite and ≥ 0");
        let mut node = self.leaves - 1 + index;
        let change = value - self.nodes[node];
        self.nodes[node] = value;
        while node > 0 {
            node = (node - 1) / 2;
            self.nodes[node] += change;
        }
    }

    /// Every node, root first and leaves last: a checkpoint keeps them as
    /// they are, since the inner sums carry the rounding of every update
    /// and summing the leaves again would not give them back bit for bit.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }

    /// A tree of `capacity` leaves with the `nodes` that [`SumTree::nodes`] gave.
    pub fn from_nodes(capacity: usize, nodes: Vec<f64>) -> Result<SumTree, ReplayError> {
        let tree = SumTree::new(capacity);
        if nodes.len() != tree.nodes.len() || nodes.iter().any(|n| !n.is_finite() || *n < 0.0) {
            return Err(ReplayError::InvalidState(format!(
                "{} sum-tree nodes for a buffer of {capacity} (it has {}), all finite and at least 0",
                nodes.len(),
                tree.nodes.len()
            )));
        }
        Ok(SumTree { nodes, ..tree })
    }

    /// The leaf whose cumulative range `[Σ_{k<i} p_k, Σ_{k≤i} p_k)` holds
    /// `mass` (0 ≤ mass < total). Zero-priority leaves are never returned.
    pub fn find(&self, mass: f64) -> usize {
        let mut mass = mass.clamp(0.0, self.total());
        let mut node = 0;
        while node < self.leaves - 1 {
            let left = 2 * node + 1;
            if mass < self.nodes[left] || self.nodes[left + 1] <= 0.0 {
                node = left;
            } else {
                mass -= self.nodes[left];
                node = left + 1;
            }
        }
        node - (self.leaves - 1)
    }
}

/// β of the importance sampling weights, annealed linearly from `start` to
/// `end` over `steps` learner steps, then held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BetaSchedule {
    pub start: f64,
    pub end: f64,
    pub steps: u64,
}

impl Default for BetaSchedule {
    /// The OCTOPUS paper's schedule: 0.4 to 1 over 2·10⁶ steps.
    fn default() -> BetaSchedule {
        BetaSchedule { start: 0.4, end: 1.0, steps: 2_000_000 }
    }
}

impl BetaSchedule {
    pub fn value(&self, step: u64) -> f64 {
        if self.steps == 0 {
            return self.end;
        }
        let progress = (step as f64 / self.steps as f64).min(1.0);
        self.start + (self.end - self.start) * progress
    }
}

/// A sampled minibatch: positions in the buffer, the transitions, and their
/// importance sampling weights (the largest is 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Batch<'a, T> {
    pub indices: Vec<usize>,
    pub items: Vec<&'a T>,
    pub weights: Vec<f64>,
}

/// Why a buffer cannot do what was asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    #[error("cannot sample {wanted} transitions from a buffer holding {held}")]
    TooFew { wanted: usize, held: usize },
    #[error("priority update for position {index}, but the buffer holds {held}")]
    OutOfRange { index: usize, held: usize },
    #[error("TD error {0} is not finite")]
    NonFinite(f64),
    #[error("invalid sampling state: {0}")]
    InvalidState(String),
}

/// What sampling depends on besides the transitions themselves: the next
/// slot to write, the highest priority seen, and the sum-tree. A buffer
/// restored with it samples and overwrites as the saved one would have.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplingState {
    pub next: usize,
    pub max_priority: f64,
    pub nodes: Vec<f64>,
}

/// Where a buffer keeps what it holds: slots `0..len()`, written in order
/// and then overwritten ring-wise. A `Vec` is one; an agent may keep its
/// transitions in flat arrays instead, with no heap allocation per item.
pub trait Slots {
    type Item;
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Writes `item` at `index`: `len()` (the ring is filling) or below it.
    fn put(&mut self, index: usize, item: Self::Item);
}

impl<T> Slots for Vec<T> {
    type Item = T;

    fn len(&self) -> usize {
        Vec::len(self)
    }

    fn put(&mut self, index: usize, item: T) {
        if index == Vec::len(self) {
            self.push(item);
        } else {
            self[index] = item;
        }
    }
}

/// Sampled positions and their importance sampling weights (the largest is 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub indices: Vec<usize>,
    pub weights: Vec<f64>,
}

/// A fixed-size ring of transitions sampled in proportion to priority^α,
/// kept in `S` (a `Vec` of them unless told otherwise).
#[derive(Debug, Clone)]
pub struct PrioritizedReplay<T, S = Vec<T>> {
    items: S,
    _item: std::marker::PhantomData<fn() -> T>,
    tree: SumTree,
    next: usize,
    alpha: f64,
    /// Added to |TD error| so that no transition gets priority 0 for good.
    epsilon: f64,
    max_priority: f64,
}

impl<T> PrioritizedReplay<T> {
    /// `alpha` = 0 is uniform replay; the paper uses 0.6.
    pub fn new(capacity: usize, alpha: f64) -> PrioritizedReplay<T> {
        PrioritizedReplay::with_slots(Vec::with_capacity(capacity.min(1 << 16)), capacity, alpha)
    }

    /// Draws `size` transitions, one from each of `size` equal slices of the
    /// total priority (the paper's stratified sampling), with their weights.
    pub fn sample<R: Rng + ?Sized>(&self, size: usize, beta: f64, rng: &mut R) -> Result<Batch<'_, T>, ReplayError> {
        let Sample { indices, weights } = self.sample_positions(size, beta, rng)?;
        let items = indices.iter().map(|&i| &self.items[i]).collect();
        Ok(Batch { indices, items, weights })
    }

    /// The stored transitions in buffer order (for checkpoints).
    pub fn items(&self) -> &[T] {
        &self.items
    }
}

impl<T, S: Slots<Item = T>> PrioritizedReplay<T, S> {
    /// A buffer of `capacity` transitions kept in `slots` (empty).
    pub fn with_slots(slots: S, capacity: usize, alpha: f64) -> PrioritizedReplay<T, S> {
        assert!(slots.is_empty(), "a new buffer starts empty");
        PrioritizedReplay {
            items: slots,
            _item: std::marker::PhantomData,
            tree: SumTree::new(capacity),
            next: 0,
            alpha,
            epsilon: 1e-6,
            max_priority: 1.0,
        }
    }

    /// Where the transitions are kept.
    pub fn slots(&self) -> &S {
        &self.items
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    pub fn capacity(&self) -> usize {
        self.tree.capacity()
    }

    /// What a checkpoint keeps beside the transitions.
    pub fn sampling_state(&self) -> SamplingState {
        SamplingState { next: self.next, max_priority: self.max_priority, nodes: self.tree.nodes().to_vec() }
    }

    /// Puts back what [`PrioritizedReplay::sampling_state`] gave, once the
    /// transitions are back in their slots.
    pub fn restore_sampling(&mut self, state: SamplingState) -> Result<(), ReplayError> {
        let held = self.len();
        let wraps = held == self.capacity();
        if !(state.next < self.capacity() && (state.next == held % self.capacity() || wraps))
            || !(state.max_priority.is_finite() && state.max_priority > 0.0)
        {
            return Err(ReplayError::InvalidState(format!(
                "next slot {} and highest priority {} for {held} transitions in {} slots",
                state.next,
                state.max_priority,
                self.capacity()
            )));
        }
        self.tree = SumTree::from_nodes(self.capacity(), state.nodes)?;
        self.next = state.next;
        self.max_priority = state.max_priority;
        Ok(())
    }

    /// Adds a transition at the highest priority seen so far, overwriting
    /// the oldest once the buffer is full.
    pub fn push(&mut self, item: T) {
        let index = self.next;
        self.items.put(index, item);
        self.tree.set(index, self.max_priority.powf(self.alpha));
        self.next = (index + 1) % self.capacity();
    }

    /// The positions [`PrioritizedReplay::sample`] draws, with their
    /// weights, for a buffer whose slots are read by position.
    pub fn sample_positions<R: Rng + ?Sized>(
        &self,
        size: usize,
        beta: f64,
        rng: &mut R,
    ) -> Result<Sample, ReplayError> {
        if size == 0 || size > self.len() {
            return Err(ReplayError::TooFew { wanted: size, held: self.len() });
        }
        let total = self.tree.total();
        let slice = total / size as f64;
        let held = self.len() as f64;
        let mut indices = Vec::with_capacity(size);
        let mut weights = Vec::with_capacity(size);
        for k in 0..size {
            let mass = slice * (k as f64 + rng.random::<f64>());
            let index = self.tree.find(mass).min(self.len() - 1);
            let probability = self.tree.get(index) / total;
            indices.push(index);
            weights.push((held * probability).powf(-beta));
        }
        // Normalising by the largest weight in the batch keeps the updates
        // bounded, as the paper does.
        let largest = weights.iter().copied().fold(f64::MIN_POSITIVE, f64::max);
        for weight in &mut weights {
            *weight /= largest;
        }
        Ok(Sample { indices, weights })
    }

    /// Sets the priorities of sampled positions from their new TD errors
    /// (for BDQ, the sum over branches of the absolute TD errors).
    pub fn update(&mut self, indices: &[usize], td_errors: &[f64]) -> Result<(), ReplayError> {
        for (&index, &error) in indices.iter().zip(td_errors) {
            if index >= self.len() {
                return Err(ReplayError::OutOfRange { index, held: self.len() });
            }
            if !error.is_finite() {
                return Err(ReplayError::NonFinite(error));
            }
            let priority = error.abs() + self.epsilon;
            self.max_priority = self.max_priority.max(priority);
            self.tree.set(index, priority.powf(self.alpha));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::SeedableRng;

    #[test]
    fn the_sum_tree_adds_up_and_finds_cumulative_ranges() {
        let mut tree = SumTree::new(5);
        for (index, priority) in [1.0, 2.0, 0.0, 3.0, 4.0].into_iter().enumerate() {
            tree.set(index, priority);
        }
        assert_eq!(tree.total(), 10.0);
        // Cumulative ranges: [0,1) → 0, [1,3) → 1, leaf 2 has none, [3,6) → 3, [6,10) → 4.
        let cases = [(0.0, 0), (0.999, 0), (1.0, 1), (2.999, 1), (3.0, 3), (5.999, 3), (6.0, 4), (9.999, 4), (10.0, 4)];
        for (mass, leaf) in cases {
            assert_eq!(tree.find(mass), leaf, "mass {mass}");
        }
        tree.set(4, 0.5);
        assert_eq!(tree.total(), 6.5);
    }

    #[test]
    fn sampling_frequencies_follow_priority_to_the_alpha() {
        let alpha = 0.6;
        let mut replay = PrioritizedReplay::new(4, alpha);
        for i in 0..4 {
            replay.push(i);
        }
        let errors = [0.5, 1.0, 2.0, 4.0];
        replay.update(&[0, 1, 2, 3], &errors).unwrap();
        let mut rng = StdRng::seed_from_u64(7);
        let mut counts = [0usize; 4];
        let draws = 50_000;
        for _ in 0..draws {
            let batch = replay.sample(1, 0.4, &mut rng).unwrap();
            counts[*batch.items[0]] += 1;
        }
        let scaled: Vec<f64> = errors.iter().map(|e: &f64| (e + 1e-6).powf(alpha)).collect();
        let total: f64 = scaled.iter().sum();
        for (count, p) in counts.iter().zip(&scaled) {
            let expected = p / total;
            let observed = *count as f64 / draws as f64;
            assert!((observed - expected).abs() < 0.01, "observed {observed:.4}, expected {expected:.4}");
        }
    }

    #[test]
    fn importance_weights_are_hand_computed_and_normalised() {
        // α = 1 keeps the arithmetic plain: P = (1, 3) / 4, N = 2, β = 0.5.
        let mut replay = PrioritizedReplay::new(2, 1.0);
        replay.push("a");
        replay.push("b");
        replay.update(&[0, 1], &[1.0 - 1e-6, 3.0 - 1e-6]).unwrap();
        let mut rng = StdRng::seed_from_u64(1);
        let w = |p: f64| (2.0 * p).powf(-0.5);
        let (w_a, w_b) = (w(0.25), w(0.75));
        let mut seen_both = false;
        for _ in 0..100 {
            let batch = replay.sample(2, 0.5, &mut rng).unwrap();
            let raw: Vec<f64> = batch.items.iter().map(|item| if **item == "a" { w_a } else { w_b }).collect();
            let largest = raw.iter().copied().fold(0.0, f64::max);
            for (weight, raw) in batch.weights.iter().zip(&raw) {
                assert!((weight - raw / largest).abs() < 1e-9, "{weight} vs {}", raw / largest);
            }
            if batch.items.contains(&&"a") && batch.items.contains(&&"b") {
                seen_both = true;
                let b = batch.weights[batch.items.iter().position(|i| **i == "b").unwrap()];
                assert!((b - (1.0_f64 / 3.0).sqrt()).abs() < 1e-9, "w_b / w_a = sqrt(1/3), got {b}");
            }
        }
        assert!(seen_both);
    }

    #[test]
    fn new_transitions_enter_at_the_highest_priority_and_the_oldest_is_overwritten() {
        let mut replay = PrioritizedReplay::new(3, 0.6);
        for i in 0..3 {
            replay.push(i);
        }
        // The highest priority sits in another slot than the one the next
        // push overwrites, so that keeping the old slot's priority fails.
        replay.update(&[1], &[9.0]).unwrap();
        let highest = (9.0_f64 + 1e-6).powf(0.6);
        assert!(replay.tree.get(0) < highest);
        replay.push(3);
        assert_eq!(replay.items(), [3, 1, 2], "position 0 held the oldest");
        assert!((replay.tree.get(0) - highest).abs() < 1e-9, "the new transition has the highest priority");
        assert!((replay.tree.get(1) - highest).abs() < 1e-9);
        assert_eq!(replay.len(), 3);
    }

    #[test]
    fn beta_anneals_linearly_then_holds() {
        let beta = BetaSchedule::default();
        assert_eq!(beta.value(0), 0.4);
        assert!((beta.value(1_000_000) - 0.7).abs() < 1e-12);
        assert_eq!(beta.value(2_000_000), 1.0);
        assert_eq!(beta.value(9_000_000), 1.0);
    }

    #[test]
    fn bad_requests_are_errors() {
        let mut replay = PrioritizedReplay::new(2, 0.6);
        replay.push(1);
        let mut rng = StdRng::seed_from_u64(3);
        assert_eq!(replay.sample(2, 0.4, &mut rng).unwrap_err(), ReplayError::TooFew { wanted: 2, held: 1 });
        assert_eq!(replay.update(&[1], &[1.0]).unwrap_err(), ReplayError::OutOfRange { index: 1, held: 1 });
        assert!(matches!(replay.update(&[0], &[f64::NAN]).unwrap_err(), ReplayError::NonFinite(_)));
    }
}
