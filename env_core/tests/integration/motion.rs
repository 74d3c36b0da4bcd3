//! The motion layer's outcomes, each produced on purpose: reached, already_there, unreachable,
//! planning_failed (a goal inside an object, checked by the collision checker first) and
//! not_reached (a move that ignores collisions into the table).

use env_core::arm::{top_down, Side};
use env_core::motion::{self, CollisionChecker, MotionConfig, MoveOutcome};
use env_core::robot::HOME_Q;
use env_core::scene::Scene;
use nalgebra::{Isometry3, Translation3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn pose(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), top_down(0.0))
}

fn scene_with_block() -> Scene {
    let mut scene = Scene::new(&HOME_Q, &HOME_Q).unwrap();
    // A 20 cm block on the table in front of the right arm, heavy enough not to be pushed.
    scene.add_box(
        "block",
        [0.1, 0.1, 0.1],
        &Isometry3::translation(0.5, -0.3, 0.1),
        5000.0,
        [0.2, 0.2, 0.8],
        false,
    );
    scene
}

#[test]
fn every_outcome_can_be_produced() {
    let cfg = MotionConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut scene = scene_with_block();
    let side = Side::Right;
    let ok = motion::move_to(
        &mut scene,
        side,
        &pose(0.35, -0.05, 0.3),
        false,
        &cfg,
        &mut rng,
    );
    assert_eq!(ok, MoveOutcome::Reached);
    let here = scene.arm(side).tcp_world(&scene.world);
    assert_eq!(
        motion::move_to(&mut scene, side, &here, false, &cfg, &mut rng),
        MoveOutcome::AlreadyThere
    );
    let far = motion::move_to(
        &mut scene,
        side,
        &pose(1.6, -0.3, 0.3),
        false,
        &cfg,
        &mut rng,
    );
    assert!(matches!(far, MoveOutcome::Unreachable(_)), "{far:?}");
    // Inside the block: the goal configuration collides, found before any path is searched.
    let inside = motion::move_to(
        &mut scene,
        side,
        &pose(0.5, -0.3, 0.12),
        false,
        &cfg,
        &mut rng,
    );
    match &inside {
        MoveOutcome::PlanningFailed(why) => {
            assert!(why.contains("collides with object 'block'"), "{why}")
        }
        other => panic!("expected planning_failed, got {other:?}"),
    }
    // Ignoring collisions, into the table: the motors cannot get there.
    let blocked = motion::move_to(
        &mut scene,
        side,
        &pose(0.35, 0.0, -0.04),
        true,
        &cfg,
        &mut rng,
    );
    match blocked {
        MoveOutcome::NotReached { position_error, .. } => {
            assert!(position_error > 0.01, "{position_error}")
        }
        other => panic!("expected not_reached, got {other:?}"),
    }
}

#[test]
fn the_collision_checker_sees_the_block_and_the_path_around_it() {
    let cfg = MotionConfig::default();
    let scene = scene_with_block();
    let arm = scene.arm(Side::Right);
    let q0 = arm.q(&scene.world);
    let local = |p: &Isometry3<f64>| arm.base.inverse() * p;
    let ik = |p: &Isometry3<f64>| arm.kin.ik(&local(p), &q0, &Default::default()).unwrap();
    let checker = CollisionChecker::new(&scene, Side::Right, &cfg);
    let in_block = ik(&pose(0.5, -0.3, 0.12));
    let what = checker
        .collision_at(&in_block)
        .expect("inside the block collides");
    assert!(what.contains("block"), "{what}");
    assert!(checker.collision_at(&q0).is_none(), "home is free");
    assert!(!checker.segment_free(&q0, &in_block, cfg.check_resolution));
    // Over the block, both sides: the planner finds a free path between them.
    let a = ik(&pose(0.5, -0.05, 0.25));
    let b = ik(&pose(0.5, -0.55, 0.25));
    assert!(checker.collision_at(&a).is_none() && checker.collision_at(&b).is_none());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut scene2 = scene_with_block();
    let side = Side::Right;
    assert_eq!(
        motion::move_to(
            &mut scene2,
            side,
            &pose(0.5, -0.05, 0.25),
            false,
            &cfg,
            &mut rng
        ),
        MoveOutcome::Reached
    );
    let path =
        motion::plan(&scene2, side, &b, false, &cfg, &mut rng).expect("a path over the block");
    let checker2 = CollisionChecker::new(&scene2, side, &cfg);
    assert!(path
        .windows(2)
        .all(|w| checker2.segment_free(&w[0], &w[1], cfg.check_resolution)));
}
