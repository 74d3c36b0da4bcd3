//! `env_core`: the simulation core of the bimanual benchmark.
//!
//! Pure Rust (no Python): Rapier physics for two Franka Panda arms at a table,
//! f64 kinematics, keyframe motion with collision-checked planning, and the
//! perception geometry (voxel grids). The Python front (`python_env`) is a thin
//! PyO3 layer over the plain data types exposed here.

pub mod action;
pub mod arm;
pub mod camera;
pub mod convert;
pub mod error;
pub mod kinematics;
pub mod motion;
pub mod observation;
pub mod robot;
pub mod scene;
pub mod sim;
pub mod snapshot;
pub mod tasks;
pub mod voxel;

pub use error::{Result, SimError};
