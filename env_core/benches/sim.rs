//! Simulator benchmarks: kinematics, physics steps with both arms moving, and
//! one keyframe move end to end.

use criterion::{criterion_group, criterion_main, Criterion};
use env_core::kinematics::{IkOptions, Kinematics};
use env_core::robot::HOME_Q;
use std::hint::black_box;

fn kinematics(c: &mut Criterion) {
    let kin = Kinematics::panda().unwrap();
    c.bench_function("fk", |b| b.iter(|| kin.fk(black_box(&HOME_Q))));
    let mut q = HOME_Q;
    q[0] += 0.4;
    q[3] += 0.3;
    let target = kin.fk(&q);
    c.bench_function("ik_from_home", |b| {
        b.iter(|| kin.ik(black_box(&target), &HOME_Q, &IkOptions::default()).unwrap())
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
