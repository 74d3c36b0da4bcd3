//! `env_core`'s integration tests, as one test binary (one link instead of six, and all the tests
//! share the test threads): `cargo test --release -p env_core --test integration [FILTER]`.

mod camera;
mod module_graph;
mod motion;
mod physics;
mod snapshot;
mod tasks;
