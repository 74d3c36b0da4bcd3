//! The four tasks through the episode interface: each scripted expert solves
//! its task with either acting arm, doing nothing does not, each success check
//! rejects the state that breaks its key condition, and an expert episode is
//! deterministic for its seed.

use env_core::arm::Side;
use env_core::sim::{ArmAction, KeyframeAction, Sim};
use env_core::tasks::TaskKind;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Runs the expert to its end (every keyframe must execute), returning whether
/// the task is solved.
fn run_expert(sim: &mut Sim) -> bool {
    while let Some(action) = sim.expert_action() {
        let report = sim.step(&action);
        assert!(
            report.failure().is_none(),
            "seed {} step {}: {:?}",
            sim.seed(),
            sim.episode_step(),
            report.failure()
        );
    }
    assert!(sim.episode_step() <= env_core::sim::MAX_EPISODE_STEPS);
    sim.success()
}

/// The current pose and gripper state of `side`: an action that moves nothing.
fn hold(sim: &Sim, side: Side) -> ArmAction {
    let p = sim.tcp_pose(side);
    ArmAction {
        position: [p[0], p[1], p[2]],
        quaternion: [p[3], p[4], p[5], p[6]],
        gripper_open: sim.gripper_open(side),
        ignore_collisions: true,
    }
}

fn hold_both(sim: &Sim) -> KeyframeAction {
    KeyframeAction { arms: [hold(sim, Side::Left), hold(sim, Side::Right)] }
}

/// Runs the expert with the stabilizing arm's part replaced by holding still.
fn run_expert_without_stabilizing(sim: &mut Sim) {
    let stab = sim.acting_arm().other();
    while let Some(mut action) = sim.expert_action() {
        action.arms[stab.index()] = hold(sim, stab);
        sim.step(&action);
    }
}

fn object_position(sim: &Sim, name: &str) -> [f64; 3] {
    let body = sim.scene.object_by_name(name).expect("object exists").body;
    let t = sim.scene.world.bodies[body].translation();
    [t.x as f64, t.y as f64, t.z as f64]
}

fn expert_succeeds(task: TaskKind, seeds: &[u64]) {
    let mut sim = Sim::new(task).unwrap();
    for &seed in seeds {
        for acting in Side::BOTH {
            sim.reset(seed, Some(acting)).unwrap();
            assert!(!sim.success(), "{} seed {seed}: solved before acting", task.name());
            assert!(
                run_expert(&mut sim),
                "{} seed {seed} {} acting: expert failed",
                task.name(),
                acting.name()
            );
        }
    }
}

#[test]
fn open_jar_expert_succeeds() {
    expert_succeeds(TaskKind::OpenJar, &[0, 1, 2]);
}

#[test]
fn open_drawer_expert_succeeds() {
    expert_succeeds(TaskKind::OpenDrawer, &[0, 1, 2]);
}

#[test]
fn put_item_in_drawer_expert_succeeds() {
    expert_succeeds(TaskKind::PutItemInDrawer, &[0, 1, 2]);
}

#[test]
fn hand_over_item_expert_succeeds() {
    expert_succeeds(TaskKind::HandOverItem, &[0, 1, 2]);
}

#[test]
fn doing_nothing_fails_every_task() {
    for task in TaskKind::ALL {
        let mut sim = Sim::new(task).unwrap();
        sim.reset(3, None).unwrap();
        for _ in 0..3 {
            let report = sim.step(&hold_both(&sim));
            assert!(report.failure().is_none());
        }
        assert!(!sim.success(), "{}", task.name());
    }
}

#[test]
fn open_jar_needs_the_jar_held() {
    let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
    sim.reset(2, Some(Side::Right)).unwrap();
    assert!(run_expert(&mut sim));
    // Letting go of the jar with the lid off: not solved any more.
    let mut release = hold_both(&sim);
    release.arms[Side::Left.index()].gripper_open = true;
    sim.step(&release);
    assert_eq!(sim.held_object(Side::Right).as_deref(), Some("lid"));
    assert!(!sim.success());

    // Without the stabilizing hand the jar turns with the lid (the thread's
    // friction beats the jar's on the table): the lid never comes off and
    // lifting it lifts the whole jar.
    sim.reset(2, Some(Side::Right)).unwrap();
    run_expert_without_stabilizing(&mut sim);
    let jar = object_position(&sim, "jar");
    let lid = object_position(&sim, "lid");
    assert!(jar[2] > 0.05, "the jar hangs from its lid: {jar:?}");
    assert!((lid[2] - jar[2] - 0.1).abs() < 0.02, "the lid is still screwed on: jar {jar:?} lid {lid:?}");
    assert!(!sim.success());
}

/// `side`'s current TCP moved by `dz` and turned by `yaw` (rad, about world z).
fn moved(sim: &Sim, side: Side, dz: f64, yaw: f64) -> KeyframeAction {
    let p = sim.tcp_pose(side);
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_quaternion(Quaternion::new(p[6], p[3], p[4], p[5]));
    let mut action = hold_both(sim);
    let a = &mut action.arms[side.index()];
    a.position[2] += dz;
    a.quaternion = [q.i, q.j, q.k, q.w];
    action
}

#[test]
fn open_jar_lid_comes_off_only_after_a_quarter_turn() {
    let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
    sim.reset(1, Some(Side::Left)).unwrap();
    // The expert's keyframes up to both grasps (jar by the right hand, lid by the left).
    for _ in 0..6 {
        let action = sim.expert_action().unwrap();
        assert!(sim.step(&action).failure().is_none());
    }
    assert_eq!(sim.held_object(Side::Left).as_deref(), Some("lid"));
    let grasp_z = sim.tcp_pose(Side::Left)[2];
    let lid_over_jar = |sim: &Sim| object_position(sim, "lid")[2] - object_position(sim, "jar")[2];
    let seated = lid_over_jar(&sim);
    // Tries to pull the lid 3 cm up, then goes back to the grasp height;
    // returns how far the lid rose off its seat.
    let pull = |sim: &mut Sim| {
        sim.step(&moved(sim, Side::Left, 0.03, 0.0));
        let rise = lid_over_jar(sim) - seated;
        let back = grasp_z - sim.tcp_pose(Side::Left)[2];
        sim.step(&moved(sim, Side::Left, back, 0.0));
        rise
    };
    // Screwed on: pulling does not take the lid off, nor after a 60 degree turn.
    assert!(pull(&mut sim).abs() < 0.003);
    sim.step(&moved(&sim, Side::Left, 0.0, 60f64.to_radians()));
    assert!(pull(&mut sim).abs() < 0.003);
    assert!(!sim.success());
    // Past 90 degrees the thread lets go.
    sim.step(&moved(&sim, Side::Left, 0.0, 40f64.to_radians()));
    assert!(pull(&mut sim) > 0.025);
    sim.step(&moved(&sim, Side::Left, 0.12, 0.0));
    assert!(sim.success());
}

#[test]
fn open_drawer_without_holding_drags_the_cabinet() {
    let mut sim = Sim::new(TaskKind::OpenDrawer).unwrap();
    for acting in Side::BOTH {
        sim.reset(4, Some(acting)).unwrap();
        let before = object_position(&sim, "cabinet");
        run_expert_without_stabilizing(&mut sim);
        let after = object_position(&sim, "cabinet");
        let moved = ((after[0] - before[0]).powi(2) + (after[1] - before[1]).powi(2)).sqrt();
        assert!(moved > 0.05, "{} acting: the unheld cabinet slid only {moved:.3} m", acting.name());
        assert!(!sim.success());
    }
}

#[test]
fn put_item_in_drawer_fails_with_the_item_outside_the_drawer() {
    let mut sim = Sim::new(TaskKind::PutItemInDrawer).unwrap();
    sim.reset(5, None).unwrap();
    assert!(run_expert(&mut sim));
    // The same item back on the table beside the cabinet.
    let body = sim.scene.object_by_name("item").unwrap().body;
    let p = object_position(&sim, "item");
    sim.scene.world.bodies[body].set_translation(rapier3d::math::Vector::new(0.3, p[1] as f32, 0.02), true);
    sim.step_physics(60);
    assert!(!sim.success());
}

#[test]
fn hand_over_is_solved_only_once_the_acting_hand_alone_holds_the_cube() {
    let mut sim = Sim::new(TaskKind::HandOverItem).unwrap();
    for acting in Side::BOTH {
        let stab = acting.other();
        sim.reset(6, Some(acting)).unwrap();
        let (mut stab_only_high, mut both) = (false, false);
        while let Some(action) = sim.expert_action() {
            assert!(sim.step(&action).failure().is_none());
            let held = |s: Side| sim.held_object(s).as_deref() == Some("cube");
            let high = object_position(&sim, "cube")[2] > 0.2;
            if held(stab) && !held(acting) && high {
                stab_only_high = true;
                assert!(!sim.success(), "held by the wrong hand");
            }
            if held(stab) && held(acting) {
                both = true;
                assert!(high && !sim.success(), "held by both hands");
            }
        }
        assert!(stab_only_high && both, "the expert passes through both states");
        assert!(sim.success());
    }
}

#[test]
fn expert_episodes_are_deterministic() {
    for task in TaskKind::ALL {
        let run = || {
            let mut sim = Sim::new(task).unwrap();
            sim.reset(7, None).unwrap();
            run_expert(&mut sim);
            sim.state_vector()
        };
        let (a, b) = (run(), run());
        assert!(a == b, "{}: states differ", task.name());
    }
}
