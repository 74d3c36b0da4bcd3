use env_core::arm::{top_down, Side};
use env_core::motion::{self, MotionConfig};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
fn pose(x: f64, y: f64, z: f64) -> Isometry3<f64> { Isometry3::from_parts(Translation3::new(x, y, z), top_down(0.0)) }
fn main() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let cube = scene.add_box("cube", [0.025; 3], &Isometry3::translation(0.45, -0.1, 0.025), 500.0, [0.8, 0.1, 0.1], true);
    let cfg = MotionConfig::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let side = Side::Right;
    println!("{:?}", motion::move_to(&mut scene, side, &pose(0.45, -0.1, 0.12), false, &cfg, &mut rng));
    println!("{:?}", motion::move_to(&mut scene, side, &pose(0.45, -0.1, 0.025), true, &cfg, &mut rng));
    println!("cube {:?}", scene.world.bodies[scene.objects[cube].body].translation());
    scene.arm_mut(side).gripper_open = false;
    for k in 0..80 {
        scene.arm_mut(side).finger_target -= 0.2/240.0;
        scene.step();
        let arm = scene.arm(side);
        if k % 5 == 0 {
            let fc: Vec<_> = arm.colliders.iter().filter(|c| c.link >= 9).map(|c| c.handle).collect();
            let oc = scene.objects[cube].colliders[0];
            let d: Vec<f32> = fc.iter().map(|&f| scene.world.narrow_phase.contact_pair(f, oc).map(|p| p.manifolds().iter().flat_map(|m| m.points.iter().map(|c| c.dist)).fold(99.0, f32::min)).unwrap_or(-99.0)).collect();
            let fcol = &scene.world.colliders[fc[0]];
            let fb = &scene.world.bodies[arm.bodies[9]];
            println!("collider {:?} body {:?} fk {:?}", fcol.position().translation, fb.translation(), arm.link_poses_at(&arm.q(&scene.world), arm.fingers(&scene.world)[0])[9].translation.vector.as_slice());
            println!("k {k} fingers {:?} target {:.4} dists {:?} held {:?}", arm.fingers(&scene.world), arm.finger_target, d, scene.held_object(side));
        }
    }
}
