//! Physics-level tests of the scene: holding a pose under gravity, keyframe
//! moves, grasping, determinism.

use env_core::arm::{top_down, Side};
use env_core::motion::{self, MotionConfig, MoveOutcome};
use env_core::robot::HOME_Q;
use env_core::scene::{Scene, DT};
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn both_arms_hold_home_under_gravity_for_10_s() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let steps = (10.0 / DT) as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        scene.step();
        for side in Side::BOTH {
            let q = scene.arm(side).q(&scene.world);
            for i in 0..7 {
                worst = worst.max((q[i] - HOME_Q[i]).abs());
            }
        }
    }
    println!("worst home deviation over 10 s: {worst:.5} rad");
    assert!(worst < 0.01, "deviation {worst} rad");
}

fn pose(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), top_down(0.0))
}

#[test]
fn keyframe_move_reaches_its_target() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let cfg = MotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for (side, target) in [
        (Side::Left, pose(0.45, 0.25, 0.2)),
        (Side::Right, pose(0.5, -0.1, 0.15)),
    ] {
        let out = motion::move_to(&mut scene, side, &target, false, &cfg, &mut rng);
        let reached = scene.arm(side).tcp_world(&scene.world);
        let dp = (reached.translation.vector - target.translation.vector).norm();
        let dr = reached.rotation.angle_to(&target.rotation).to_degrees();
        println!("{side:?}: {out:?} {:.2} mm {:.3} deg", dp * 1e3, dr);
        assert_eq!(out, MoveOutcome::Reached);
        assert!(dp < 0.005 && dr < 2.0);
    }
}

fn cube_scene() -> (Scene, usize) {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    let cube = scene.add_box(
        "cube",
        [0.025; 3],
        &Isometry3::translation(0.45, -0.1, 0.025),
        500.0,
        [0.8, 0.1, 0.1],
        true,
    );
    (scene, cube)
}

#[test]
fn grasp_attaches_and_release_detaches_a_cube() {
    let (mut scene, cube) = cube_scene();
    let cfg = MotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let side = Side::Right;
    assert_eq!(
        motion::move_to(
            &mut scene,
            side,
            &pose(0.45, -0.1, 0.12),
            false,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    // The last approach enters the cube's neighbourhood: collisions ignored, as PerAct's grasp keyframes.
    assert_eq!(
        motion::move_to(
            &mut scene,
            side,
            &pose(0.45, -0.1, 0.025),
            true,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    motion::actuate_gripper(&mut scene, side, false, &cfg);
    assert_eq!(scene.held_object(side), Some("cube"));
    let fingers = scene.arm(side).fingers(&scene.world);
    assert!(
        fingers[0] > 0.02 && fingers[0] < 0.03,
        "fingers stop on the cube: {fingers:?}"
    );
    assert_eq!(
        motion::move_to(
            &mut scene,
            side,
            &pose(0.45, -0.1, 0.3),
            false,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    let z = scene.world.bodies[scene.objects[cube].body].translation().z;
    assert!(z > 0.25, "cube lifted with the hand: z = {z}");
    motion::actuate_gripper(&mut scene, side, true, &cfg);
    assert_eq!(scene.held_object(side), None);
    for _ in 0..240 {
        scene.step();
    }
    let z = scene.world.bodies[scene.objects[cube].body].translation().z;
    assert!(z < 0.03, "released cube falls back to the table: z = {z}");
}

#[test]
fn a_70_n_squeeze_holds_a_cube_by_friction_through_a_lift() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    // 6 cm, 15 g, not graspable: nothing attaches it.
    let cube = scene.add_box(
        "cube",
        [0.03; 3],
        &Isometry3::translation(0.45, -0.1, 0.03),
        69.4,
        [0.8, 0.1, 0.1],
        false,
    );
    let body = scene.objects[cube].body;
    let cfg = MotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let side = Side::Right;
    assert_eq!(
        motion::move_to(
            &mut scene,
            side,
            &pose(0.45, -0.1, 0.13),
            false,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    assert_eq!(
        motion::move_to(
            &mut scene,
            side,
            &pose(0.45, -0.1, 0.03),
            true,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    motion::actuate_gripper(&mut scene, side, false, &cfg);
    assert_eq!(scene.held_object(side), Some("cube"));
    assert!(
        scene.arm(side).grasp.is_none(),
        "held by friction, not attached"
    );
    assert_eq!(
        scene.payload(side),
        0.0,
        "on the table the cube weighs nothing in the hand"
    );
    let f = scene.arm(side).fingers(&scene.world);
    // The pads meet the faces: each sinks less than a millimetre.
    assert!(
        (f[0] + f[1] - 0.06).abs() < 0.002 && (f[0] - f[1]).abs() < 1e-3,
        "fingers {f:?}"
    );
    let squeeze = scene.contact_force(side, body);
    assert!(
        (squeeze - 140.0).abs() < 20.0,
        "both pads press 70 N: {squeeze:.1} N in all"
    );
    assert_eq!(
        motion::move_to(
            &mut scene,
            side,
            &pose(0.45, -0.1, 0.3),
            false,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    for _ in 0..240 {
        scene.step();
    }
    let z = scene.world.bodies[body].translation().z;
    assert!(z > 0.29, "cube lifted with the hand: z = {z}");
    assert!(
        scene.max_slip(side) < 0.003,
        "slip {} m",
        scene.max_slip(side)
    );
    let mass = scene.world.bodies[body].mass() as f64;
    assert!(
        (scene.payload(side) - mass).abs() < 1e-9,
        "carried, its weight counts"
    );
    motion::actuate_gripper(&mut scene, side, true, &cfg);
    assert_eq!(scene.held_object(side), None);
    for _ in 0..240 {
        scene.step();
    }
    assert!(
        scene.world.bodies[body].translation().z < 0.04,
        "released, the cube falls"
    );
}

#[test]
fn fingertips_are_the_ends_of_the_finger_pads() {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    scene.step();
    let arm = scene.arm(Side::Left);
    let [a, b] = arm.fingertips(&scene.world);
    let f = arm.fingers(&scene.world);
    // Pad centres lie 1 cm outside their inner faces, which are at the joint positions.
    assert!(
        ((a - b).norm() - (f[0] + f[1] + 0.02)).abs() < 1e-4,
        "{}",
        (a - b).norm()
    );
    let hand = arm.hand_pose(&scene.world);
    let mid = hand.inverse_transform_point(&nalgebra::Point3::from((a.coords + b.coords) / 2.0));
    assert!(
        (mid.z - 0.1124).abs() < 1e-4 && mid.x.abs() < 1e-4,
        "{mid:?}"
    );
    assert!((arm.open_fraction(&scene.world) - 1.0).abs() < 1e-3);
}

#[test]
fn closing_on_nothing_grasps_nothing() {
    let (mut scene, _) = cube_scene();
    motion::actuate_gripper(&mut scene, Side::Left, false, &MotionConfig::default());
    assert_eq!(scene.held_object(Side::Left), None);
    let f = scene.arm(Side::Left).fingers(&scene.world);
    assert!(f[0] < 0.002 && f[1] < 0.002, "fully closed: {f:?}");
}

fn state_bits(scene: &Scene) -> Vec<u32> {
    let mut bits = Vec::new();
    for (_, b) in scene.world.bodies.iter() {
        let p = b.position();
        for v in [
            p.translation.x,
            p.translation.y,
            p.translation.z,
            p.rotation.x,
            p.rotation.y,
            p.rotation.z,
            p.rotation.w,
        ] {
            bits.push(v.to_bits());
        }
        let v = b.linvel();
        bits.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
    }
    bits
}

#[test]
fn same_inputs_give_bit_identical_state_after_500_steps() {
    let run = || {
        let (mut scene, _) = cube_scene();
        // Drop the cube from a height and swing both arms so that contacts and motors matter.
        let body = scene.objects[0].body;
        scene.world.bodies[body]
            .set_translation(rapier3d::math::Vector::new(0.45, -0.1, 0.3), true);
        for k in 0..500 {
            let s = (k as f64 * DT * 3.0).sin();
            scene.arm_mut(Side::Left).q_target[0] = 0.5 * s;
            scene.arm_mut(Side::Right).q_target[1] = 0.3 * s;
            scene.step();
        }
        state_bits(&scene)
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), b.len());
    assert!(a == b, "states differ");
}

/// The vendored Rapier's patched multibody dynamics (`vendor/README.md`: the mass matrices on
/// each link's dofs only, the joint constraints' unit solves done once) simulate what Rapier's
/// own code simulates, bit for bit: expert episodes of every task, run both ways, give the
/// same states after every keyframe step. (The switch is process-wide; a test running beside
/// this one in reference mode computes the same numbers, only slower.)
#[test]
fn patched_multibody_dynamics_match_rapier_bit_for_bit() {
    use env_core::sim::Sim;
    use env_core::tasks::TaskKind;
    let episode = |task: TaskKind, seed: u64, reference: bool| {
        rapier3d::dynamics::set_reference_multibody_dynamics(reference);
        let mut sim = Sim::new(task).unwrap();
        sim.reset(seed, None).unwrap();
        // `state_vector` widens the f32 values to f64, exactly: equal bits, equal states.
        let bits =
            |sim: &Sim| -> Vec<u64> { sim.state_vector().iter().map(|v| v.to_bits()).collect() };
        let mut states = vec![bits(&sim)];
        while let Some(action) = sim.expert_action() {
            let report = sim.step(&action);
            states.push(bits(&sim));
            if report.failure().is_some() || sim.success() {
                break;
            }
        }
        rapier3d::dynamics::set_reference_multibody_dynamics(false);
        (states, sim.success())
    };
    for (i, task) in TaskKind::ALL.into_iter().enumerate() {
        // One episode a task, a different seed each (the test's cost is most of this binary's).
        for seed in [3 + 11 * i as u64] {
            let (patched, ok) = episode(task, seed, false);
            let (reference, ok_reference) = episode(task, seed, true);
            assert!(
                patched.len() > 3,
                "{task:?} seed {seed}: {} states",
                patched.len()
            );
            assert_eq!(ok, ok_reference, "{task:?} seed {seed}: success differs");
            for (k, (a, b)) in patched.iter().zip(&reference).enumerate() {
                assert!(
                    a == b,
                    "{task:?} seed {seed}: the states differ after keyframe step {k}"
                );
            }
            assert_eq!(
                patched.len(),
                reference.len(),
                "{task:?} seed {seed}: episode lengths differ"
            );
        }
    }
}
