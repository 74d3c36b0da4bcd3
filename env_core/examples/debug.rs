use env_core::arm::{top_down, Side};
use env_core::kinematics::IkOptions;
use env_core::motion::{self, CollisionChecker, MotionConfig};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
fn main() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let t0 = Isometry3::from_parts(Translation3::new(0.45, 0.25, 0.2), top_down(0.0));
    println!("{:?}", motion::move_to(&mut scene, Side::Left, &t0, false, &MotionConfig::default(), &mut rng));
    let arm = scene.arm(Side::Right);
    println!("right q now {:?}", arm.q(&scene.world));
    let target = Isometry3::from_parts(Translation3::new(0.5, -0.1, 0.15), top_down(0.0));
    let q = arm.kin.ik(&(arm.base.inverse() * target), &arm.q(&scene.world), &IkOptions::default()).unwrap();
    println!("q {q:?}");
    let c = CollisionChecker::new(&scene, Side::Right);
    println!("{:?}", c.collision_at(&q));
    println!("now {:?}", c.collision_at(&arm.q(&scene.world)));
}
