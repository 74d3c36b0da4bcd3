//! Criterion benchmarks of `env_core`, in `benches/`: `cargo bench -p env_bench [--bench sim|camera|voxel]`.
//! They live in a crate of their own so that criterion (a dev-dependency) is built only for
//! `cargo bench`, not for every `cargo test -p env_core`.
