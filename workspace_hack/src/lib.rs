//! Empty on purpose: this crate exists for its `Cargo.toml`, which makes every cargo
//! invocation of the workspace resolve the same dependency features (see there).
