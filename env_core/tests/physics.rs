//! Physics-level tests of the scene: holding a pose under gravity, keyframe
//! moves, grasping, determinism.

use env_core::arm::{top_down, Side};
use env_core::motion::{self, MotionConfig, MoveOutcome};
use env_core::robot::HOME_Q;
use env_core::scene::{Scene, DT};
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn both_arms_hold_home_under_gravity_for_10_s() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let steps = (10.0 / DT) as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        scene.step();
        for side in Side::BOTH {
            let q = scene.arm(side).q(&scene.world);
            for i in 0..7 {
                worst = worst.max((q[i] - HOME_Q[i]).abs());
            }
        }
    }
    println!("worst home deviation over 10 s: {worst:.5} rad");
    assert!(worst < 0.01, "deviation {worst} rad");
}

fn pose(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), top_down(0.0))
}

#[test]
fn keyframe_move_reaches_its_target() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let cfg = MotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (side, target) in [(Side::Left, pose(0.45, 0.25, 0.2)), (Side::Right, pose(0.5, -0.1, 0.15))] {
        let out = motion::move_to(&mut scene, side, &target, false, &cfg, &mut rng);
        let reached = scene.arm(side).tcp_world(&scene.world);
        let dp = (reached.translation.vector - target.translation.vector).norm();
        let dr = reached.rotation.angle_to(&target.rotation).to_degrees();
        println!("{side:?}: {out:?} {:.2} mm {:.3} deg", dp * 1e3, dr);
        assert_eq!(out, MoveOutcome::Reached);
        assert!(dp < 0.005 && dr < 2.0);
    }
}
