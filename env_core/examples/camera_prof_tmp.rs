use env_core::camera::{render, scene_cameras, CameraConfig};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::Isometry3;
fn main() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    scene.add_box("cube", [0.025; 3], &Isometry3::translation(0.45, -0.1, 0.025), 500.0, [0.8, 0.1, 0.1], true);
    scene.add_box("block", [0.06, 0.03, 0.04], &Isometry3::translation(0.35, 0.15, 0.04), 500.0, [0.1, 0.7, 0.2], true);
    let cams = scene_cameras(&scene, &CameraConfig::default()).unwrap();
    for c in &cams {
        let one = [c.clone()];
        for _ in 0..20 { render(&scene, &one).unwrap(); }
        let t = std::time::Instant::now();
        for _ in 0..200 { render(&scene, &one).unwrap(); }
        println!("{} {:.3} ms", c.name, t.elapsed().as_secs_f64() / 200.0 * 1e3);
    }
}
