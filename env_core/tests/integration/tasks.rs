//! The four tasks through the episode interface: each scripted expert solves
//! its task with either acting arm; each success check (the reference's and
//! the strict one) rejects the state that breaks its key condition; friction
//! grasps hold what they lift; a hooked handle pulls its drawer; idle arms
//! never succeed; the jar thread option behaves as documented; and an expert
//! episode is deterministic for its seed.

use env_core::arm::Side;
use env_core::sim::{ArmAction, KeyframeAction, Sim};
use env_core::tasks::{TaskKind, TaskOptions};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rapier3d::math::Vector;

/// Runs the expert to its end or its success (as the environment ends an
/// episode; every keyframe must execute), returning whether the task is solved.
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
        if sim.success() {
            break;
        }
    }
    assert!(sim.episode_step() <= env_core::sim::MAX_EPISODE_STEPS);
    sim.success()
}

/// Runs expert keyframes until `done` holds (at most `max` of them).
fn run_expert_until(sim: &mut Sim, max: usize, done: impl Fn(&Sim) -> bool) {
    for _ in 0..max {
        if done(sim) {
            return;
        }
        let a = sim.expert_action().expect("the expert has keyframes left");
        let report = sim.step(&a);
        assert!(
            report.failure().is_none(),
            "seed {}: {:?}",
            sim.seed(),
            report.failure()
        );
    }
    assert!(
        done(sim),
        "seed {}: not reached within {max} keyframes",
        sim.seed()
    );
}

/// Runs the expert's keyframes to the end of its plan, past success.
fn run_expert_to_the_end(sim: &mut Sim) {
    while let Some(action) = sim.expert_action() {
        let report = sim.step(&action);
        assert!(
            report.failure().is_none(),
            "seed {}: {:?}",
            sim.seed(),
            report.failure()
        );
    }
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
    KeyframeAction {
        arms: [hold(sim, Side::Left), hold(sim, Side::Right)],
    }
}

/// `side`'s current TCP moved by `d` and turned by `yaw` (rad, about world z);
/// the other arm holds.
fn moved(sim: &Sim, side: Side, d: [f64; 3], yaw: f64) -> KeyframeAction {
    let p = sim.tcp_pose(side);
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_quaternion(Quaternion::new(p[6], p[3], p[4], p[5]));
    let mut action = hold_both(sim);
    let a = &mut action.arms[side.index()];
    for (x, dx) in a.position.iter_mut().zip(d) {
        *x += dx;
    }
    a.quaternion = [q.i, q.j, q.k, q.w];
    action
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

fn place(sim: &mut Sim, name: &str, p: [f64; 3]) {
    let body = sim.scene.object_by_name(name).expect("object exists").body;
    let b = &mut sim.scene.world.bodies[body];
    b.set_translation(Vector::new(p[0] as f32, p[1] as f32, p[2] as f32), true);
    b.set_linvel(Vector::ZERO, true);
    b.set_angvel(Vector::ZERO, true);
}

fn expert_succeeds(task: TaskKind, seeds: &[u64]) {
    let mut sim = Sim::new(task).unwrap();
    for &seed in seeds {
        for acting in Side::BOTH {
            sim.reset(seed, Some(acting)).unwrap();
            assert!(
                !sim.success(),
                "{} seed {seed}: solved before acting",
                task.name()
            );
            assert!(
                run_expert(&mut sim),
                "{} seed {seed} {} acting: expert failed",
                task.name(),
                acting.name()
            );
            assert!(
                sim.success_strict(),
                "{} seed {seed} {} acting: strict check fails",
                task.name(),
                acting.name()
            );
            // What the friction-held objects slipped in their hands (m).
            let slip = Side::BOTH.map(|s| sim.max_slip(s));
            assert!(
                slip.iter().all(|&s| s < 0.03),
                "{} seed {seed}: slip {slip:?}",
                task.name()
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
fn idle_arms_never_succeed() {
    for task in TaskKind::ALL {
        let mut sim = Sim::new(task).unwrap();
        for seed in 0..6 {
            sim.reset(seed, None).unwrap();
            for _ in 0..3 {
                let report = sim.step(&hold_both(&sim));
                assert!(report.failure().is_none());
                assert!(
                    !sim.success() && !sim.success_strict(),
                    "{} seed {seed}",
                    task.name()
                );
            }
        }
    }
}

#[test]
fn only_the_lid_and_the_item_attach_to_a_hand() {
    for (task, graspable) in [
        (TaskKind::OpenJar, vec!["lid"]),
        (TaskKind::OpenDrawer, vec![]),
        (TaskKind::PutItemInDrawer, vec!["item"]),
        (TaskKind::HandOverItem, vec![]),
    ] {
        let sim = Sim::new(task).unwrap();
        let names: Vec<&str> = sim
            .scene
            .objects
            .iter()
            .filter(|o| o.graspable)
            .map(|o| o.name.as_str())
            .collect();
        assert_eq!(names, graspable, "{}", task.name());
    }
}

#[test]
fn open_jar_check_needs_the_lid_off_and_the_jar_held() {
    let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
    sim.reset(2, Some(Side::Right)).unwrap();
    assert!(run_expert(&mut sim));
    assert!(sim.success_strict(), "the expert unscrews the lid");
    // The jar is held by friction alone, the lid by the grasp rule.
    assert_eq!(sim.held_object(Side::Left).as_deref(), Some("jar"));
    assert!(sim.scene.arm(Side::Left).grasp.is_none());
    assert_eq!(sim.held_object(Side::Right).as_deref(), Some("lid"));
    let lid_up = object_position(&sim, "lid");
    // Lid back on the jar: not solved.
    let jar = sim.scene.object_by_name("jar").unwrap().body;
    let seat_height =
        env_core::tasks::open_jar::LID_BOTTOM + env_core::tasks::open_jar::LID_HEIGHT / 2.0;
    let seat =
        sim.scene.body_pose(jar) * nalgebra::Point3::new(0.0, 0.0, seat_height * jar_scale(&sim));
    let mut release = hold_both(&sim);
    release.arms[Side::Right.index()].gripper_open = true;
    sim.step(&release);
    place(&mut sim, "lid", [seat.x, seat.y, seat.z + 0.001]);
    sim.step_physics(5);
    assert!(!sim.success() && !sim.success_strict(), "lid on");
    // Lid off again, jar let go: not solved.
    place(&mut sim, "lid", lid_up);
    sim.step_physics(1);
    let mut drop = hold_both(&sim);
    drop.arms[Side::Left.index()].gripper_open = true;
    sim.step(&drop);
    assert!(!sim.success() && !sim.success_strict(), "jar dropped");
}

/// The jar's scale: its body's top (the shoulder) over its height at scale 1.
fn jar_scale(sim: &Sim) -> f64 {
    let jar = sim.scene.object_by_name("jar").unwrap().body;
    let c = sim.scene.object_by_name("jar").unwrap().colliders[0];
    let aabb = sim.scene.world.colliders[c].compute_aabb();
    let z0 = sim.scene.body_pose(jar).translation.z;
    (aabb.maxs.z as f64 - z0) / env_core::tasks::open_jar::BODY_HEIGHT
}

#[test]
fn a_friction_grasp_lifts_the_jar_and_the_cube() {
    // The expert's stabilizing grasp of the jar, then 5 cm up.
    let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
    sim.reset(1, Some(Side::Left)).unwrap();
    let stab = Side::Right;
    run_expert_until(&mut sim, 6, |sim| {
        sim.held_object(stab).as_deref() == Some("jar")
    });
    let before = object_position(&sim, "jar");
    sim.step(&moved(&sim, stab, [0.0, 0.0, 0.05], 0.0));
    let after = object_position(&sim, "jar");
    assert!(
        after[2] - before[2] > 0.045,
        "the jar rose {} m",
        after[2] - before[2]
    );
    assert_eq!(sim.held_object(stab).as_deref(), Some("jar"));
    assert!(sim.max_slip(stab) < 0.005, "slip {} m", sim.max_slip(stab));
    assert!(
        sim.scene.payload(stab) > 0.2,
        "a carried jar counts: {} kg",
        sim.scene.payload(stab)
    );

    // The hand-over cube, lifted 25 cm by the stabilizing hand's friction.
    let mut sim = Sim::new(TaskKind::HandOverItem).unwrap();
    sim.reset(3, Some(Side::Right)).unwrap();
    let stab = Side::Left;
    let start = object_position(&sim, "cube");
    for _ in 0..3 {
        let a = sim.expert_action().unwrap();
        assert!(sim.step(&a).failure().is_none());
    }
    let up = object_position(&sim, "cube");
    assert!(
        up[2] - start[2] > 0.24,
        "the cube rose {} m",
        up[2] - start[2]
    );
    assert_eq!(sim.held_object(stab).as_deref(), Some("cube"));
    assert!(
        sim.scene.arm(stab).grasp.is_none(),
        "held by friction, not attached"
    );
    assert!(sim.max_slip(stab) < 0.005, "slip {} m", sim.max_slip(stab));
}

#[test]
fn the_resting_hand_holds_the_cabinet_and_without_it_the_cabinet_slides() {
    let mut sim = Sim::new(TaskKind::OpenDrawer).unwrap();
    for acting in Side::BOTH {
        sim.reset(4, Some(acting)).unwrap();
        let before = object_position(&sim, "cabinet");
        assert!(run_expert(&mut sim));
        let after = object_position(&sim, "cabinet");
        let slid = ((after[0] - before[0]).powi(2) + (after[1] - before[1]).powi(2)).sqrt();
        assert!(
            slid < 0.02,
            "{} acting: the held cabinet slid {slid:.3} m",
            acting.name()
        );
        // Resting on the cabinet, the hand does not count its weight.
        assert_eq!(sim.scene.payload(acting.other()), 0.0);

        sim.reset(4, Some(acting)).unwrap();
        run_expert_without_stabilizing(&mut sim);
        let after = object_position(&sim, "cabinet");
        let slid = ((after[0] - before[0]).powi(2) + (after[1] - before[1]).powi(2)).sqrt();
        assert!(
            slid > 0.05,
            "{} acting: the unheld cabinet slid only {slid:.3} m",
            acting.name()
        );
        assert!(!sim.success() && !sim.success_strict());
    }
}

#[test]
fn open_drawer_check_needs_the_drawer_open_and_a_fingertip_on_the_top() {
    let mut sim = Sim::new(TaskKind::OpenDrawer).unwrap();
    sim.reset(5, None).unwrap();
    assert!(run_expert(&mut sim));
    let acting = sim.acting_arm();
    let stab = acting.other();
    // Closed fingers hooked the bottom handle and pulled (no attachment).
    assert_eq!(sim.held_object(acting).as_deref(), Some("drawer_bottom"));
    assert!(sim.scene.arm(acting).grasp.is_none());
    // The stabilizing hand lifted off the top: not solved.
    let mut lift = hold_both(&sim);
    lift.arms[stab.index()].position[2] += 0.05;
    sim.step(&lift);
    assert!(!sim.success() && !sim.success_strict(), "cabinet not held");
    // Back down on the top, the drawer pushed shut by the acting hand: not solved.
    let mut down = hold_both(&sim);
    down.arms[stab.index()].position[2] -= 0.05;
    sim.step(&down);
    assert!(sim.success(), "held again, the drawer still open");
    let out = sim.tcp_pose(acting);
    let drawer = sim.scene.object_by_name("drawer_bottom").unwrap().body;
    let axis = sim.scene.body_pose(drawer).rotation * Vector3::x();
    let mut push = hold_both(&sim);
    for i in 0..3 {
        push.arms[acting.index()].position[i] = out[i] - axis[i] * 0.12;
    }
    sim.step(&push);
    assert!(!sim.success() && !sim.success_strict(), "drawer closed");
}

#[test]
fn a_hooked_handle_pulls_its_drawer() {
    // put_item_in_drawer's stabilizing arm: closed fingers on the top handle, pulled.
    let mut sim = Sim::new(TaskKind::PutItemInDrawer).unwrap();
    sim.reset(0, Some(Side::Left)).unwrap();
    let top = sim.scene.object_by_name("drawer_top").unwrap().body;
    let cabinet = sim.scene.object_by_name("cabinet").unwrap().body;
    let out = |sim: &Sim| {
        (sim.scene.body_pose(cabinet).inverse() * sim.scene.body_pose(top))
            .translation
            .x
    };
    let closed = out(&sim);
    let stab = Side::Right;
    run_expert_until(&mut sim, 8, |sim| out(sim) - closed > 0.14);
    assert_eq!(sim.held_object(stab).as_deref(), Some("drawer_top"));
    assert!(
        sim.scene.arm(stab).grasp.is_none(),
        "hooked by friction, not attached"
    );
    assert!(
        sim.max_slip(stab) < 0.01,
        "the handle slipped {} m",
        sim.max_slip(stab)
    );
}

/// Neighbouring drawers never touch (each meets only the arms, the items and the table),
/// so pulling one open leaves the others in their bays.
#[test]
fn a_pulled_drawer_leaves_its_neighbours_in_their_bays() {
    let mut sim = Sim::new(TaskKind::PutItemInDrawer).unwrap();
    sim.reset(3, Some(Side::Left)).unwrap();
    let body = |name: &str| sim.scene.object_by_name(name).unwrap().body;
    let (top, middle, bottom, cabinet) = (
        body("drawer_top"),
        body("drawer_middle"),
        body("drawer_bottom"),
        body("cabinet"),
    );
    let out = |sim: &Sim, drawer| {
        (sim.scene.body_pose(cabinet).inverse() * sim.scene.body_pose(drawer))
            .translation
            .x
    };
    let drawers = [top, middle, bottom];
    let closed = drawers.map(|d| out(&sim, d));
    run_expert_until(&mut sim, 8, |sim| out(sim, top) - closed[0] > 0.14);
    for (d, c) in drawers.iter().zip(closed).skip(1) {
        assert!(
            (out(&sim, *d) - c).abs() < 1e-3,
            "a neighbour moved {} m",
            out(&sim, *d) - c
        );
    }
    let world = &sim.scene.world;
    for pair in world.narrow_phase.contact_pairs() {
        let parent = |c: rapier3d::prelude::ColliderHandle| world.colliders[c].parent();
        let (a, b) = (parent(pair.collider1), parent(pair.collider2));
        let both_drawers =
            drawers.iter().any(|d| Some(*d) == a) && drawers.iter().any(|d| Some(*d) == b);
        assert!(!both_drawers, "two drawers are in contact");
    }
}

#[test]
fn put_item_check_needs_the_item_in_the_drawer() {
    let mut sim = Sim::new(TaskKind::PutItemInDrawer).unwrap();
    sim.reset(5, None).unwrap();
    assert!(run_expert(&mut sim));
    assert!(sim.success_strict(), "the item lies in the drawer, let go");
    // The same item back on the table beside the cabinet.
    let p = object_position(&sim, "item");
    place(&mut sim, "item", [0.3, p[1], 0.02]);
    sim.step_physics(60);
    assert!(!sim.success() && !sim.success_strict());
}

#[test]
fn hand_over_check_needs_the_cube_in_the_box_and_the_strict_one_the_acting_hand_alone() {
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
                assert!(
                    !sim.success() && !sim.success_strict(),
                    "still with the stabilizing hand"
                );
            }
            if held(stab) && held(acting) {
                both = true;
                assert!(high && !sim.success_strict(), "held by both hands");
            }
            if sim.success() {
                break;
            }
        }
        assert!(
            stab_only_high && both,
            "the expert passes through both states"
        );
        assert!(sim.success() && sim.success_strict());
        // The cube put down elsewhere: not solved.
        let p = object_position(&sim, "cube");
        let mut open = hold_both(&sim);
        open.arms[acting.index()].gripper_open = true;
        sim.step(&open);
        place(&mut sim, "cube", [p[0] + 0.1, p[1], 0.03]);
        sim.step_physics(30);
        assert!(!sim.success() && !sim.success_strict());
    }
}

#[test]
fn without_the_thread_the_lid_lifts_straight_off_and_only_the_strict_check_wants_the_turn() {
    let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
    sim.reset(1, Some(Side::Left)).unwrap();
    run_expert_until(&mut sim, 8, |sim| {
        sim.held_object(Side::Left).as_deref() == Some("lid")
    });
    sim.step(&moved(&sim, Side::Left, [0.0, 0.0, 0.1], 0.0));
    assert!(object_position(&sim, "lid")[2] - object_position(&sim, "jar")[2] > 0.15);
    assert!(sim.success(), "the reference's check: lid off, jar held");
    assert!(!sim.success_strict(), "not unscrewed");
}

#[test]
fn the_unscrewing_counts_from_the_tightest_angle() {
    // No thread joint: the strict check wants the lid turned 90 degrees
    // anti-clockwise on its seat, counted from its most clockwise angle.
    for (turns, unscrewed) in [(vec![60.0], false), (vec![-40.0, 100.0], true)] {
        let mut sim = Sim::new(TaskKind::OpenJar).unwrap();
        sim.reset(1, Some(Side::Left)).unwrap();
        run_expert_until(&mut sim, 8, |sim| {
            sim.held_object(Side::Left).as_deref() == Some("lid")
        });
        for deg in &turns {
            sim.step(&moved(&sim, Side::Left, [0.0; 3], f64::to_radians(*deg)));
        }
        sim.step(&moved(&sim, Side::Left, [0.0, 0.0, 0.1], 0.0));
        assert!(sim.success(), "{turns:?}: lid off, jar held");
        assert_eq!(sim.success_strict(), unscrewed, "{turns:?}");
    }
}

#[test]
fn with_the_thread_the_lid_comes_off_only_after_a_quarter_turn_checked_every_step() {
    let options = TaskOptions { jar_thread: true };
    assert!(
        Sim::with_options(TaskKind::OpenDrawer, options).is_err(),
        "the option is open_jar's"
    );
    let mut sim = Sim::with_options(TaskKind::OpenJar, options).unwrap();
    sim.reset(1, Some(Side::Left)).unwrap();
    run_expert_until(&mut sim, 8, |sim| {
        sim.held_object(Side::Left).as_deref() == Some("lid")
    });
    let grasp_z = sim.tcp_pose(Side::Left)[2];
    let lid_over_jar = |sim: &Sim| object_position(sim, "lid")[2] - object_position(sim, "jar")[2];
    let seated = lid_over_jar(&sim);
    // Tries to pull the lid 3 cm up, then goes back to the grasp height;
    // returns how far the lid rose off its seat.
    let pull = |sim: &mut Sim| {
        sim.step(&moved(sim, Side::Left, [0.0, 0.0, 0.03], 0.0));
        let rise = lid_over_jar(sim) - seated;
        let back = grasp_z - sim.tcp_pose(Side::Left)[2];
        sim.step(&moved(sim, Side::Left, [0.0, 0.0, back], 0.0));
        rise
    };
    // Screwed on: pulling does not take the lid off, nor after a 60 degree turn.
    assert!(pull(&mut sim).abs() < 0.003);
    sim.step(&moved(&sim, Side::Left, [0.0; 3], 60f64.to_radians()));
    assert!(pull(&mut sim).abs() < 0.003);
    assert!(!sim.success());
    // One keyframe that turns past 90 degrees and lifts: the thread lets go
    // during it, so the same keyframe takes the lid up.
    sim.step(&moved(
        &sim,
        Side::Left,
        [0.0, 0.0, 0.1],
        40f64.to_radians(),
    ));
    assert!(
        lid_over_jar(&sim) - seated > 0.08,
        "rose {}",
        lid_over_jar(&sim) - seated
    );
    assert!(sim.success() && sim.success_strict());
}

#[test]
fn expert_episodes_are_deterministic() {
    for task in TaskKind::ALL {
        let run = || {
            let mut sim = Sim::new(task).unwrap();
            sim.reset(7, None).unwrap();
            run_expert_to_the_end(&mut sim);
            (
                sim.state_vector(),
                sim.success(),
                Side::BOTH.map(|s| sim.max_slip(s)),
            )
        };
        let (a, b) = (run(), run());
        assert!(a == b, "{}: states differ", task.name());
    }
}

/// The stabilizing arm's rest is one function of the cabinet pose: on
/// any seed (start noise, placement, scale) it is its side's canonical
/// spot and hand turn in the cabinet frame, which a policy can learn,
/// rather than whichever of 16 rests moved the noisy joints least.
#[test]
fn the_expert_rests_on_its_sides_canonical_spot_whatever_the_seed() {
    let mut sim = Sim::new(TaskKind::OpenDrawer).unwrap();
    for seed in [2, 7, 19, 40, 77] {
        for acting in Side::BOTH {
            sim.reset(seed, Some(acting)).unwrap();
            let stab = acting.other();
            let cabinet = sim.scene.object_by_name("cabinet").unwrap().body;
            // Keyframes: two noise moves, the pre-rest, the rest; the
            // phase is planned from the cabinet pose when it starts.
            let (mut rest, mut frame) = (None, None);
            for k in 0..4 {
                if k == 2 {
                    frame = Some(sim.scene.body_pose(cabinet));
                }
                let action = sim.expert_action().unwrap();
                rest = Some(action.arms[stab.index()].pose());
                sim.step(&action);
            }
            let local = frame.unwrap().inverse() * rest.unwrap();
            let (cx, cy, ck) = env_core::tasks::open_drawer::REST_CANONICAL[stab.index()];
            let t = local.translation.vector;
            // The scale is sampled in +-5 %: the spot is (cx, cy) times it.
            let s = t.x / cx;
            assert!((0.9..1.1).contains(&s), "seed {seed}: {t:?}");
            assert!((t.y - cy * s).abs() < 1e-9, "seed {seed}: {t:?}");
            let turn = env_core::arm::top_down(ck as f64 * std::f64::consts::FRAC_PI_2);
            let angle = local.rotation.angle_to(&turn);
            // The carcass settles on the table within a hair of level.
            assert!(
                angle < 1e-3,
                "seed {seed} {acting:?}: turned {angle} rad off"
            );
        }
    }
}

/// put_item_in_drawer's stabilizing hand grasps the top handle one way up per
/// arm (left upright, right upside down: mirror images), not whichever way
/// moves its joints least, so that the demos' grasp labels share one roll.
#[test]
fn put_item_grasps_the_handle_one_way_up_per_arm() {
    let mut sim = Sim::new(TaskKind::PutItemInDrawer).unwrap();
    for seed in 0..6 {
        for acting in Side::BOTH {
            sim.reset(seed, Some(acting)).unwrap();
            let stab = acting.other();
            let grasp = std::iter::from_fn(|| {
                let a = sim.expert_action()?;
                sim.step(&a);
                Some(a.arms[stab.index()].clone())
            })
            .find(|arm| !arm.gripper_open)
            .expect("the stabilizing hand closes on the handle");
            let up = (grasp.pose().rotation * Vector3::y()).z;
            let want = if stab == Side::Left { 1.0 } else { -1.0 };
            assert!(
                up * want > 0.99,
                "seed {seed}, {} stabilizing: the hand's y axis has z {up:.3}",
                stab.name()
            );
        }
    }
}
