//! Renders the three scene cameras (left arm at home, right hand lowered over
//! a cube) and writes binary PPM files: per camera RGB, depth (scaled to 8
//! bits, nearer = darker, no hit = black) and segmentation (false colour), and
//! `cameras.ppm`, a grid of all nine (rows RGB / depth / segmentation, columns
//! front / wrist_left / wrist_right), to look at the views:
//!
//! `cargo run --release -p env_core --example camera_snapshot -- [OUT_DIR]`
//! (default `/tmp/cameras`).

use std::fs;
use std::path::PathBuf;

use env_core::arm::{top_down, Side};
use env_core::camera::{render, scene_cameras, CameraConfig};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// Distinct colours for segment ids (cycled).
const PALETTE: [[u8; 3]; 8] = [
    [0, 0, 0],
    [150, 110, 80],
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [23, 190, 207],
];

fn write_ppm(path: &PathBuf, width: usize, height: usize, rgb: &[u8]) -> std::io::Result<()> {
    let mut bytes = format!("P6\n{width} {height}\n255\n").into_bytes();
    bytes.extend_from_slice(rgb);
    fs::write(path, bytes)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "/tmp/cameras".into()),
    );
    fs::create_dir_all(&out)?;
    let mut scene = Scene::new(&HOME_Q, &HOME_Q)?;
    scene.add_box(
        "red_cube",
        [0.025; 3],
        &Isometry3::translation(0.45, -0.1, 0.025),
        500.0,
        [0.8, 0.1, 0.1],
        true,
    );
    scene.add_box(
        "green_block",
        [0.06, 0.03, 0.04],
        &Isometry3::from_parts(
            Translation3::new(0.35, 0.15, 0.04),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
        ),
        500.0,
        [0.1, 0.7, 0.2],
        true,
    );
    // Lower the right hand over the cube so its wrist camera has something to grasp.
    let right = scene.arm(Side::Right);
    let target = Isometry3::from_parts(Translation3::new(0.45, -0.1, 0.15), top_down(0.0));
    let q = right
        .kin
        .ik(
            &(right.base.inverse() * target),
            &HOME_Q,
            &Default::default(),
        )
        .map_err(|e| format!("ik: {e}"))?;
    scene.arms[Side::Right.index()].teleport(&mut scene.world, &q, 0.04);
    let cfg = CameraConfig::default();
    let cameras = scene_cameras(&scene, &cfg)?;
    let (w, h, gap) = (cfg.width, cfg.height, 4);
    let grid_w = 3 * w + 2 * gap;
    let mut grid = vec![255u8; 3 * grid_w * (3 * h + 2 * gap)];
    for (col, img) in render(&scene, &cameras)?.iter().enumerate() {
        let name = &img.camera.name;
        let max = img.depth.iter().cloned().fold(0.0f32, f32::max).max(1e-6);
        let depth: Vec<u8> = img
            .depth
            .iter()
            .flat_map(|&d| [(255.0 * d / max) as u8; 3])
            .collect();
        let seg: Vec<u8> = img
            .segmentation
            .iter()
            .flat_map(|&s| PALETTE[s as usize % PALETTE.len()])
            .collect();
        for (row, (kind, pixels)) in [("rgb", &img.rgb), ("depth", &depth), ("seg", &seg)]
            .into_iter()
            .enumerate()
        {
            write_ppm(&out.join(format!("{name}_{kind}.ppm")), w, h, pixels)?;
            for y in 0..h {
                let at = 3 * ((row * (h + gap) + y) * grid_w + col * (w + gap));
                grid[at..at + 3 * w].copy_from_slice(&pixels[3 * y * w..3 * (y + 1) * w]);
            }
        }
        println!("{name}: {:?}", img.camera.world_from_camera);
    }
    write_ppm(&out.join("cameras.ppm"), grid_w, 3 * h + 2 * gap, &grid)?;
    println!("wrote {}", out.display());
    Ok(())
}
