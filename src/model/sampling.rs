//! Uniform random starts in configuration space (Method 2's samples).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The initial condition of sample `index`: its own ChaCha stream of `seed`, so
/// a sample never depends on batch size, thread count, shard or backend.
pub fn random_start(n: usize, seed: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    (0..2 * n).map(|_| rng.random::<f64>()).collect()
}

/// Initial conditions of samples `range`, flattened.
pub fn random_starts(n: usize, seed: u64, range: std::ops::Range<u64>) -> Vec<f64> {
    range.flat_map(|k| random_start(n, seed, k)).collect()
}
