//! # bench: scaling benchmarks and the patterns they fold
//!
//! [`patterns`] generates Miura-ori with exact rigid-folding targets and a non-rigid
//! waterbomb grid at any size; `benches/` holds the criterion benchmarks and `src/bin/report.rs`
//! turns criterion's results into BENCHMARKS.md's tables.

pub mod patterns;

/// The shortest of `runs` timings of `f`, in seconds: the examples' quick timings (this
/// machine is noisy, and the best run is the one least disturbed; the recorded figures come
/// from criterion).
pub fn best_of(runs: usize, mut f: impl FnMut()) -> f64 {
    (0..runs.max(1))
        .map(|_| {
            let t = std::time::Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}
