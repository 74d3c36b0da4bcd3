//! Voxelisation speed: three 128x128 cameras' worth of points (49,152) uniformly
//! inside a 0.8 m cube, into the 50³ VoxAct-B grid. Target: <= 2 ms per call.
//!
//! Uniform points are a pessimistic case: they occupy ~40 k distinct voxels, where
//! real camera points lie on surfaces and share far fewer.
//!
//! Run: `cargo bench -p env_bench --bench voxel -- --measurement-time 3`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use env_core::voxel::{voxelize, VoxelGridSpec, Voxelizer, DEFAULT_GRID_SIZE};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_POINTS: usize = 3 * 128 * 128;

struct Cloud {
    points: Vec<[f32; 3]>,
    rgb: Vec<[f32; 3]>,
    attention: Vec<f32>,
}

fn cloud(centre: [f32; 3], half_width: f32, k: usize) -> Cloud {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let points = (0..N_POINTS)
        .map(|_| centre.map(|c| c + rng.random_range(-half_width..half_width)))
        .collect();
    let rgb = (0..N_POINTS)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect();
    let attention = (0..N_POINTS * k).map(|_| rng.random()).collect();
    Cloud {
        points,
        rgb,
        attention,
    }
}

fn bench_voxel(c: &mut Criterion) {
    let centre = [0.3, 0.0, 1.0];
    let hw = 0.4; // VoxAct-B's crop half-width for the drawer tasks
    let spec = VoxelGridSpec::cube(centre, hw, DEFAULT_GRID_SIZE).unwrap();
    let mut group = c.benchmark_group("voxelize_49152pts_50cubed");
    for k in [1usize, 0] {
        let cl = cloud(centre, hw, k);
        group.bench_function(format!("oneshot_k{k}"), |b| {
            b.iter(|| voxelize(&spec, black_box(&cl.points), &cl.rgb, &cl.attention, k).unwrap())
        });
        let mut vx = Voxelizer::new(spec, k).unwrap();
        group.bench_function(format!("reuse_k{k}"), |b| {
            b.iter(|| {
                vx.voxelize(black_box(&cl.points), &cl.rgb, &cl.attention)
                    .unwrap()
                    .points_used
            })
        });
        let mut out = vec![0.0f32; vx.output_len()];
        group.bench_function(format!("to_slice_k{k}"), |b| {
            b.iter(|| {
                vx.voxelize_to_slice(black_box(&cl.points), &cl.rgb, &cl.attention, &mut out)
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_voxel);
criterion_main!(benches);
