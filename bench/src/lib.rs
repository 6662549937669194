//! Shared pieces of curio's criterion benchmarks and experiment harness (see `benches/`).
