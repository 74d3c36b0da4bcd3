// Empty: `syn` is a build-dependency only so that the proc-macros of the workspace are
// compiled with the same `syn` features in every cargo invocation (see Cargo.toml).
fn main() {}
