//! The unit tests' random numbers: a small deterministic generator (xorshift), so failures
//! reproduce and the tests need no extra crate.

/// xorshift64 from a non-zero seed.
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1), 53 random bits.
    pub fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
