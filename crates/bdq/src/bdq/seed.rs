//! Random draws that a resumed run makes alike.

/// A seeded generator per (seed, counter), so that runs and resumed runs draw alike.
pub(super) trait SeedMix {
    fn seed_from_u64_mix(seed: u64, counter: u64) -> Self;
}

impl SeedMix for rand::rngs::StdRng {
    fn seed_from_u64_mix(seed: u64, counter: u64) -> Self {
        use rand::SeedableRng;
        rand::rngs::StdRng::seed_from_u64(seed ^ counter.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }
}
