//! # bench: scaling benchmarks and the patterns they fold
//!
//! [`patterns`] generates Miura-ori with exact rigid-folding targets and a non-rigid
//! waterbomb grid at any size; `benches/` holds the criterion benchmarks and `src/bin/report.rs`
//! turns criterion's results into BENCHMARKS.md's tables.

pub mod patterns;
