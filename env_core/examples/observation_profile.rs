//! The env's observation without attention, stage by stage, in one task's scene after
//! reset: render the three cameras, back-project, voxelise into 50^3 (median of many);
//! once with fresh buffers per stage, once through the env's `Observer`, which reuses them.
//!
//! `cargo run --release -p env_core --example observation_profile [-- TASK [REPEATS]]`

use std::time::Instant;

use env_core::camera;
use env_core::sim::Sim;
use env_core::tasks::TaskKind;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> env_core::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let task = TaskKind::parse(args.get(1).map(|s| s.as_str()).unwrap_or("open_drawer"))?;
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let mut sim = Sim::new(task)?;
    sim.reset(0, None)?;
    let spec = {
        sim.observer.render(&sim.scene)?;
        sim.voxel_spec(true, 50)?
    };
    let mut out = vec![0f32; 10 * 50 * 50 * 50];
    let (mut render, mut project, mut observe, mut voxelise, mut total) =
        (vec![], vec![], vec![], vec![], vec![]);
    for _ in 0..repeats {
        let cams = camera::scene_cameras(&sim.scene, &sim.observer.cameras)?;
        let t0 = Instant::now();
        let images = camera::render(&sim.scene, &cams)?;
        let t1 = Instant::now();
        let clouds: Vec<_> = images.iter().map(|i| i.point_cloud()).collect();
        let t2 = Instant::now();
        render.push((t1 - t0).as_secs_f64());
        project.push((t2 - t1).as_secs_f64());
        drop(clouds);
        // The env's path: the observer renders and back-projects into the last
        // render's buffers, then voxelises into a reused grid.
        sim.observer.invalidate();
        let t3 = Instant::now();
        sim.observer.render(&sim.scene)?;
        let t4 = Instant::now();
        sim.observer.voxelize_into(&spec, &[], 0, &mut out)?;
        let t5 = Instant::now();
        observe.push((t4 - t3).as_secs_f64());
        voxelise.push((t5 - t4).as_secs_f64());
        total.push((t5 - t3).as_secs_f64());
    }
    let ms = |v: Vec<f64>| median(v) * 1e3;
    println!(
        "{}: fresh buffers: render {:.2} ms, back-project {:.2} ms; the env's observer (buffers \
         reused): render + back-project {:.2} ms, voxelise {:.2} ms; observation {:.2} ms",
        task.name(),
        ms(render),
        ms(project),
        ms(observe),
        ms(voxelise),
        ms(total)
    );
    Ok(())
}
