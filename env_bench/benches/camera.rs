//! Camera speed: the three scene cameras (128 x 128) rendered from one
//! snapshot of the home scene with two boxes, and their back-projection.
//!
//! `cargo bench -p env_bench --bench camera -- --measurement-time 3`
//! (`RAYON_NUM_THREADS=1` for the single-thread figure).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use env_core::camera::{render, scene_cameras, CameraConfig};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::Isometry3;

fn scene() -> Scene {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    scene.add_box(
        "cube",
        [0.025; 3],
        &Isometry3::translation(0.45, -0.1, 0.025),
        500.0,
        [0.8, 0.1, 0.1],
        true,
    );
    scene.add_box(
        "block",
        [0.06, 0.03, 0.04],
        &Isometry3::translation(0.35, 0.15, 0.04),
        500.0,
        [0.1, 0.7, 0.2],
        true,
    );
    scene
}

fn cameras(c: &mut Criterion) {
    let scene = scene();
    let cfg = CameraConfig::default();
    c.bench_function("render_3_cameras_128", |b| {
        b.iter(|| render(black_box(&scene), &scene_cameras(&scene, &cfg).unwrap()).unwrap())
    });
    let images = render(&scene, &scene_cameras(&scene, &cfg).unwrap()).unwrap();
    c.bench_function("point_cloud_3_cameras_128", |b| {
        b.iter(|| {
            black_box(&images)
                .iter()
                .map(|img| img.point_cloud())
                .collect::<Vec<_>>()
        })
    });
}

criterion_group!(benches, cameras);
criterion_main!(benches);
