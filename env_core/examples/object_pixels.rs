//! How many pixels each task object covers in the front camera's image
//! (128 x 128, RLBench's 40 degree field of view), over a range of seeds
//! (the acting arm alternates with the seed): min and median per object, at
//! reset; for hand_over_item also with the cube at its highest (after the
//! stabilizing arm's lift). Prints a
//! markdown table.
//!
//! `cargo run --release -p env_core --example object_pixels [-- SEEDS]` (default 20).

use std::collections::BTreeMap;

use env_core::camera::{render, scene_cameras};
use env_core::sim::Sim;
use env_core::tasks::TaskKind;

/// Pixels per segment name in the front image.
fn front_pixels(sim: &Sim) -> env_core::Result<BTreeMap<String, usize>> {
    let cameras = scene_cameras(&sim.scene, &sim.observer.cameras)?;
    let images = render(&sim.scene, &cameras[..1])?;
    let names = sim.scene.segment_names();
    let mut counts = BTreeMap::new();
    for &s in &images[0].segmentation {
        if let Some(name) = names.get(s as usize) {
            *counts.entry(name.clone()).or_insert(0) += 1;
        }
    }
    Ok(counts)
}

fn main() -> env_core::Result<()> {
    let seeds: u64 = match std::env::args().nth(1) {
        Some(n) => n.parse().map_err(|_| {
            env_core::SimError::InvalidArgument(format!("SEEDS must be a count, got '{n}'"))
        })?,
        None => 20,
    };
    println!("| task | object | when | pixels min | pixels median |");
    println!("|---|---|---|---|---|");
    for task in TaskKind::ALL {
        let mut sim = Sim::new(task)?;
        let mut samples: BTreeMap<(String, &str), Vec<usize>> = BTreeMap::new();
        for seed in 0..seeds {
            sim.reset(seed, None)?;
            let counts = front_pixels(&sim)?;
            for name in sim.scene.objects.iter().map(|o| o.name.clone()) {
                let n = counts.get(&name).copied().unwrap_or(0);
                samples.entry((name, "reset")).or_default().push(n);
            }
            if task == TaskKind::OpenJar {
                // The reference quotes the jar with its lid.
                let n = ["jar", "lid"]
                    .iter()
                    .map(|k| counts.get(*k).copied().unwrap_or(0))
                    .sum();
                samples
                    .entry(("jar + lid".into(), "reset"))
                    .or_default()
                    .push(n);
            }
            if task == TaskKind::HandOverItem {
                // The cube at its highest: after the stabilizing arm's lift.
                let mut highest = (f64::NEG_INFINITY, 0);
                while let Some(action) = sim.expert_action() {
                    if sim.step(&action).failure().is_some() {
                        break;
                    }
                    let body = sim.scene.object_by_name("cube").map(|o| o.body);
                    let z = body.map_or(0.0, |b| sim.scene.body_pose(b).translation.z);
                    if z > highest.0 {
                        highest = (z, front_pixels(&sim)?.get("cube").copied().unwrap_or(0));
                    }
                }
                samples
                    .entry(("cube".into(), "highest"))
                    .or_default()
                    .push(highest.1);
            }
        }
        for ((name, when), mut v) in samples {
            v.sort_unstable();
            println!(
                "| {} | {name} | {when} | {} | {} |",
                task.name(),
                v[0],
                v[v.len() / 2]
            );
        }
    }
    Ok(())
}
