//! Simulator benchmarks: kinematics, physics steps with both arms moving, and
//! one keyframe move (IK + plan + execute) end to end.
//!
//! `cargo bench -p env_bench --bench sim`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use env_core::arm::{top_down, Side};
use env_core::kinematics::{IkOptions, Kinematics};
use env_core::motion::{self, MotionConfig, MoveOutcome};
use env_core::robot::HOME_Q;
use env_core::scene::{Scene, DT};
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn kinematics(c: &mut Criterion) {
    let kin = Kinematics::panda().unwrap();
    c.bench_function("fk", |b| b.iter(|| kin.fk(black_box(&HOME_Q))));
    let mut q = HOME_Q;
    q[0] += 0.4;
    q[3] += 0.3;
    let target = kin.fk(&q);
    c.bench_function("ik_from_home", |b| {
        b.iter(|| {
            kin.ik(black_box(&target), &HOME_Q, &IkOptions::default())
                .unwrap()
        })
    });
}

/// Both arms track sinusoidal joint targets: the motors, gravity
/// compensation and contacts of two moving multibodies every step.
fn physics_steps(c: &mut Criterion) {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    scene.add_box(
        "cube",
        [0.025; 3],
        &Isometry3::translation(0.45, 0.0, 0.025),
        500.0,
        [0.8, 0.1, 0.1],
        true,
    );
    let mut k = 0u64;
    c.bench_function("physics_step_both_arms_moving", |b| {
        b.iter(|| {
            let s = (k as f64 * DT * 2.0).sin();
            for side in Side::BOTH {
                let arm = scene.arm_mut(side);
                arm.q_target[0] = 0.4 * s;
                arm.q_target[1] = 0.3 * s;
                arm.q_target[3] = HOME_Q[3] + 0.3 * s;
            }
            scene.step();
            k += 1;
        })
    });
}

/// A 0.3 m reach of one arm in free space, from a fresh scene each time.
fn keyframe_move(c: &mut Criterion) {
    let cfg = MotionConfig::default();
    let start = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let from = start.arm(Side::Left).tcp_world(&start.world);
    let to = Isometry3::from_parts(
        Translation3::from(from.translation.vector + nalgebra::Vector3::new(-0.1, -0.1, -0.26)),
        top_down(0.0),
    );
    let reach = (to.translation.vector - from.translation.vector).norm();
    assert!((reach - 0.3).abs() < 0.01, "reach {reach}");
    let mut group = c.benchmark_group("keyframe_move");
    group.sample_size(20);
    group.bench_function("reach_0.3m", |b| {
        b.iter_batched(
            || Scene::new(&HOME_Q, &HOME_Q).unwrap(),
            |mut scene| {
                let mut rng = ChaCha8Rng::seed_from_u64(0);
                let out = motion::move_to(&mut scene, Side::Left, &to, false, &cfg, &mut rng);
                assert_eq!(out, MoveOutcome::Reached);
                scene
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, kinematics, physics_steps, keyframe_move);
criterion_main!(benches);
