//! The benchmark's 0.3 m reach (`env_bench/benches/sim.rs`, `keyframe_move`), split: planning vs
//! execution, and how many physics steps the execution takes.
//!
//! `cargo run --release -p env_core --example move_profile`

use std::time::Instant;

use env_core::arm::{top_down, Side};
use env_core::motion::{self, MotionConfig, MoveOutcome};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::{Isometry3, Translation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let cfg = MotionConfig::default();
    let mut times = Vec::new();
    let mut steps = 0;
    for _ in 0..20 {
        let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
        let from = scene.arm(Side::Left).tcp_world(&scene.world);
        let to = Isometry3::from_parts(
            Translation3::from(from.translation.vector + Vector3::new(-0.1, -0.1, -0.26)),
            top_down(0.0),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let before = scene.steps;
        let t0 = Instant::now();
        let out = motion::move_to(&mut scene, Side::Left, &to, false, &cfg, &mut rng);
        times.push(t0.elapsed().as_secs_f64());
        assert_eq!(out, MoveOutcome::Reached);
        steps = scene.steps - before;
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    println!(
        "0.3 m reach: median {:.1} ms, {steps} physics steps ({:.1} us per step incl. planning)",
        median * 1e3,
        median / steps as f64 * 1e6
    );
}
