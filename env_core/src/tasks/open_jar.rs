//! open_jar: the stabilizing arm grasps the jar body from the side and holds
//! it by friction; the acting arm grasps the lid from above, turns it
//! anti-clockwise and lifts it off.
//!
//! As in the reference, only the lid is registered graspable (attached on a
//! two-finger close); the jar is held by the fingers' 70 N squeeze alone.
//!
//! The thread: the reference has none (its lid lifts straight off; the turn
//! exists only in its demonstrations). A `Thread` always measures how far the
//! lid has been turned anti-clockwise on its seat, which the strict check
//! uses; with `TaskOptions::jar_thread` it also holds the lid on a revolute
//! joint with friction and limits [0, `THREAD_STOP_DEG`] (0 is screwed
//! tight) until the lid has been turned `THREAD_RELEASE_DEG`, checked every
//! physics step (`Scene::step`).

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use rapier3d::prelude::{
    Group, InteractionGroups, InteractionTestMode, RevoluteJointBuilder, RigidBodyHandle,
};

use super::common::{
    approaches, at, horizontal_pinch, noise_phase, sample_color, sample_noise, sample_position,
    sample_scale, shifted, top_down_at, Material, Part, Script, Waypoint, JAR_NOISE_XY,
    JAR_NOISE_Z,
};
use super::{Task, TaskKind, TaskOptions};
use crate::action::KeyframeAction;
use crate::arm::Side;
use crate::error::Result;
use crate::scene::{base_pose, Scene, Thread};

/// Jar at scale 1 (m), the reference's sizes (RLBench's jar x 0.81): 8.5 cm
/// of jar below the lid, 10.2 cm with the lid. The body is 7.2 cm across its
/// flats (the reference's 7.4 cm less 2 mm, see `docs/tasks.md`: at scale
/// 1.01 our fingers stand 93.5-94 % open on a 7.4 cm jar and 93.5 % on a
/// 7.3 cm one, past the reference's own 93 % "held" limit). The 5.5 cm neck rises from the body's shoulder into
/// the lid, a cap: a 6 cm disc on a skirt around the neck, which keeps the
/// lid centred on the jar.
pub const BODY_RADIUS: f64 = 0.036;
pub const BODY_HEIGHT: f64 = 0.078;
pub const NECK_RADIUS: f64 = 0.0275;
pub const NECK_TOP: f64 = 0.092;
pub const LID_RADIUS: f64 = 0.030;
pub const LID_HEIGHT: f64 = 0.017;
/// Where the lid's skirt begins (its lower edge, on the neck) and how thick
/// its disc is (m).
pub const LID_BOTTOM: f64 = 0.085;
const LID_DISC: f64 = LID_HEIGHT - (NECK_TOP - LID_BOTTOM);
/// Gap between the skirt and the neck (m). With 0.3 mm the skirt's contacts
/// with the neck jittered and the lid fell off at rest in 1 seed of 100;
/// with 1 mm it stays within 1.5 mm of its seat in all 100.
const SKIRT_CLEARANCE: f64 = 0.001;
const SKIRT_SEGMENTS: usize = 8;
/// Collision groups of the jar's body (the prism below the neck) and of the lid's skirt:
/// each filters the other out (see `add_jar`).
const JAR_BODY_GROUPS: InteractionGroups = InteractionGroups::new(
    Group::GROUP_3,
    Group::ALL.difference(Group::GROUP_4),
    InteractionTestMode::And,
);
const SKIRT_GROUPS: InteractionGroups = InteractionGroups::new(
    Group::GROUP_4,
    Group::ALL.difference(Group::GROUP_3),
    InteractionTestMode::And,
);
/// The body is a 16-sided prism, 7.2 cm across its flats: the stabilizing
/// hand closes on two opposite faces. (A cylinder touches each flat finger
/// pad along one vertical line, and under the 70 N squeeze the solver lets
/// the jar roll about the closing axis: measured, 3-8 degrees of tilt in
/// 2 s; on faces it stays upright.)
pub const BODY_SIDES: usize = 16;
/// The body stands on a square foot this tall (m), hidden under it: a
/// polygonal (or round) base on the table walks by itself under the stiff
/// contacts (measured: up to 4 cm in 5 s), a box does not.
const FOOT: f64 = 0.002;
const FOOT_HALF: f64 = 0.024;
/// Glass jar and plastic lid (kg/m^3): about 0.24 kg and 0.04 kg at scale 1.
const JAR_MATERIAL: Material = Material {
    density: 700.0,
    friction: 0.8,
};
const LID_MATERIAL: Material = Material {
    density: 900.0,
    friction: 0.8,
};
/// The lid keeps its own colour; only the jar takes the variation colour.
pub const LID_COLOR: [f32; 3] = [0.72, 0.72, 0.75];
/// Anti-clockwise turn after which the lid is unscrewed (deg).
pub const THREAD_RELEASE_DEG: f64 = 90.0;
/// The threaded joint's end stop (deg), so that the measured angle stays unambiguous.
pub const THREAD_STOP_DEG: f64 = 120.0;
/// Friction torque of the threaded joint (N m): the lid does not spin when
/// brushed, yet a jar resting on the table (not held) turns with it.
pub const THREAD_FRICTION: f32 = 0.15;
/// The lid counts as removed once its centre is this far from its seat (m).
pub const LID_AWAY_DISTANCE: f64 = 0.05;
/// The reference's "jar held": the stabilizing gripper open between these
/// fractions of its full opening, both fingers touching the jar.
pub const HELD_OPEN_FRACTION: [f64; 2] = [0.5, 0.93];

/// The reference's spawn region (0.43 x 0.48 m, world x, y), placed where
/// both arms reach the jar: the jar stands nearer the acting arm by
/// `NEARER_MARGIN`, with a random yaw.
pub const JAR_X: [f64; 2] = [0.25, 0.68];
pub const JAR_Y: [f64; 2] = [-0.24, 0.24];
const NEARER_MARGIN: f64 = 0.02;
/// The side grasp closes with its TCP this far below the body's shoulder
/// (m): the finger pads (2.2 cm wide) then end 4 mm below the shoulder, on
/// the body, and the level hand's wrist (a 4.5 cm radius around the hand
/// axis) clears the table.
const SIDE_GRASP_BELOW_SHOULDER: f64 = 0.015;
/// The lid grasp puts the fingertips this far above the shoulder (m): 3 mm
/// above the stabilizing hand's palm (its box reaches 2.5 cm above its TCP),
/// which may stand right under them, so the pads cover the lid's upper
/// 1.1 cm; the TCP is 9 mm above the fingertips.
const FINGERTIP_ABOVE_SHOULDER: f64 = 0.013;
const TCP_ABOVE_FINGERTIPS: f64 = 0.009;
/// The expert's turn: past the release angle, short of the stop (deg).
const TURN_DEG: f64 = THREAD_RELEASE_DEG + 10.0;
/// Approach distances (m): the side grasp backs off horizontally, the lid
/// grasp from above; the lift takes the lid this far up.
const APPROACH: f64 = 0.1;
const LIFT: f64 = 0.12;
/// Lid grasp yaws the expert considers (the lid is round; the wrist is not).
const LID_YAW_CANDIDATES: usize = 16;

/// The episode's objects.
struct Jar {
    jar: RigidBodyHandle,
    lid: RigidBodyHandle,
    /// Index of the lid's thread in `Scene::threads`.
    thread: usize,
    scale: f64,
}

impl Jar {
    /// The lid centre's position when screwed on, in the jar frame.
    fn seat(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, (LID_BOTTOM + LID_HEIGHT / 2.0) * self.scale)
    }
}

#[derive(Default)]
pub struct OpenJar {
    options: TaskOptions,
    jar: Option<Jar>,
    /// Start-state noise of each arm (index: `Side::index`).
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl OpenJar {
    pub fn new(options: TaskOptions) -> Self {
        Self {
            options,
            ..Self::default()
        }
    }

    fn add_jar(
        scene: &mut Scene,
        pose: Isometry3<f64>,
        scale: f64,
        color: [f32; 3],
        threaded: bool,
    ) -> Jar {
        let s = scale;
        let foot = FOOT * s;
        let body = [
            Part::prism(
                [0.0, 0.0, (BODY_HEIGHT * s + foot) / 2.0],
                BODY_RADIUS * s,
                (BODY_HEIGHT * s - foot) / 2.0,
                BODY_SIDES,
            ),
            Part::cuboid(
                [0.0, 0.0, foot / 2.0],
                [FOOT_HALF * s, FOOT_HALF * s, foot / 2.0],
            ),
            Part::cylinder(
                [0.0, 0.0, (BODY_HEIGHT + NECK_TOP) * s / 2.0],
                NECK_RADIUS * s,
                (NECK_TOP - BODY_HEIGHT) * s / 2.0,
            ),
        ];
        let jar = scene.add_compound("jar", &pose, &body, JAR_MATERIAL, color, false);
        let seat = (LID_BOTTOM + LID_HEIGHT / 2.0) * s;
        let lid_pose = pose * Isometry3::translation(0.0, 0.0, seat);
        let lid = scene.add_compound(
            "lid",
            &lid_pose,
            &lid_parts(s),
            LID_MATERIAL,
            LID_COLOR,
            true,
        );
        // The lid's skirt hangs 7 mm above the body's shoulder: within Rapier's 2 cm
        // prediction distance, so the body and the eight skirt boxes made eight contact
        // pairs, recomputed every step, that could act only if the lid sank below its
        // seat on the neck (the disc on the neck's top holds it there) or, lifted off,
        // came down skirt first on the shoulder, which no task does. They ignore each
        // other (the skirt still meets the neck, the disc the whole jar, both everything
        // else).
        let set_groups =
            |scene: &mut Scene, body: RigidBodyHandle, parts: std::ops::Range<usize>, groups| {
                let object = scene
                    .objects
                    .iter()
                    .find(|o| o.body == body)
                    .expect("just added");
                for &c in &object.colliders[parts] {
                    if let Some(collider) = scene.world.colliders.get_mut(c) {
                        collider.set_collision_groups(groups);
                    }
                }
            };
        set_groups(scene, jar, 0..1, JAR_BODY_GROUPS);
        set_groups(scene, lid, 1..1 + SKIRT_SEGMENTS, SKIRT_GROUPS);
        let joint = threaded.then(|| {
            let thread = RevoluteJointBuilder::new(Vector::Z)
                .local_anchor1(Vector::new(0.0, 0.0, seat as f32))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, THREAD_STOP_DEG.to_radians() as f32])
                .motor_velocity(0.0, 1e4)
                .motor_max_force(THREAD_FRICTION)
                .contacts_enabled(false);
            scene.world.impulse_joints.insert(jar, lid, thread, true)
        });
        let thread = scene.add_thread(Thread::new(
            jar,
            lid,
            Vector3::new(0.0, 0.0, seat),
            joint,
            THREAD_RELEASE_DEG.to_radians(),
        ));
        Jar {
            jar,
            lid,
            thread,
            scale,
        }
    }

    /// The expert: both noise moves; then the stabilizing arm grasps the jar
    /// body from the side (approached horizontally from its base; knuckle up
    /// or down) and closes on it; then the acting arm grasps the lid from
    /// above (at a yaw that leaves its wrist room for the whole turn), turns
    /// it and lifts it off.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        if let Some(p) = noise_phase(k, scene, acting, &self.noise) {
            return Some(p);
        }
        let jar = self.jar.as_ref()?;
        let s = jar.scale;
        let jar_pose = scene.body_pose(jar.jar);
        match k {
            2 => {
                let stab = acting.other();
                let centre = jar_pose.translation.vector
                    + Vector3::z() * (BODY_HEIGHT * s - SIDE_GRASP_BELOW_SHOULDER);
                let base = base_pose(stab).translation.vector;
                // Point at the jar axis from the base, turned to the nearest
                // face normal (so that the fingers close on two faces), or
                // up to two faces either way of it.
                let direct = (centre.y - base.y).atan2(centre.x - base.x);
                let jar_yaw = super::common::yaw_of(&jar_pose.rotation);
                let face = 2.0 * PI / BODY_SIDES as f64;
                let first = jar_yaw + face / 2.0;
                let nearest = first + ((direct - first) / face).round() * face;
                let plans = [0, -1, 1, -2, 2].into_iter().flat_map(|k| {
                    let yaw = nearest + k as f64 * face;
                    let back = Vector3::new(-yaw.cos(), -yaw.sin(), 0.0);
                    [true, false].into_iter().flat_map(move |up| {
                        let grasp = at(centre, horizontal_pinch(yaw, up));
                        approaches(
                            stab,
                            &shifted(&grasp, back * APPROACH),
                            vec![Waypoint::contact(stab, grasp, false, &["jar"])],
                        )
                    })
                });
                Some(plans.collect())
            }
            3 => {
                let lid = scene.body_pose(jar.lid).translation.vector;
                let shoulder = jar_pose.translation.z + BODY_HEIGHT * s;
                // The fingertips end just above the stabilizing palm.
                let centre = Vector3::new(
                    lid.x,
                    lid.y,
                    shoulder + FINGERTIP_ABOVE_SHOULDER + TCP_ABOVE_FINGERTIPS,
                );
                let plans = (0..LID_YAW_CANDIDATES).flat_map(|k| {
                    let yaw = -PI + 2.0 * PI * k as f64 / LID_YAW_CANDIDATES as f64;
                    let grasp = top_down_at(centre, yaw);
                    let rest = vec![
                        Waypoint::contact(acting, grasp, false, &["lid"]),
                        Waypoint::contact(acting, turned(&grasp), false, &["lid", "jar"]),
                        Waypoint::contact(
                            acting,
                            shifted(&turned(&grasp), Vector3::z() * LIFT),
                            false,
                            &["lid", "jar"],
                        ),
                    ];
                    approaches(acting, &shifted(&grasp, Vector3::z() * APPROACH), rest)
                });
                Some(plans.collect())
            }
            _ => None,
        }
    }

    /// Whether the lid is off: its centre farther than `LID_AWAY_DISTANCE` from its seat.
    fn lid_away(scene: &Scene, jar: &Jar) -> bool {
        let lid = Point3::from(scene.body_pose(jar.lid).translation.vector);
        let lid_in_jar = scene.body_pose(jar.jar).inverse_transform_point(&lid);
        (lid_in_jar.coords - jar.seat()).norm() > LID_AWAY_DISTANCE
    }

    /// The reference's "jar held": the stabilizing gripper is closed, open
    /// between 50 % and 93 %, and both its fingers touch the jar.
    fn jar_held(scene: &Scene, jar: &Jar, side: Side) -> bool {
        let arm = scene.arm(side);
        let open = arm.open_fraction(&scene.world);
        !arm.gripper_open
            && (HELD_OPEN_FRACTION[0]..=HELD_OPEN_FRACTION[1]).contains(&open)
            && scene.objects_between_fingers(side).contains(&jar.jar)
    }
}

/// The lid in its own frame (origin at its centre): the disc on top and the
/// skirt, an octagonal ring of boxes around the neck.
fn lid_parts(s: f64) -> Vec<Part> {
    let half = LID_HEIGHT * s / 2.0;
    let disc = LID_DISC * s;
    let mut parts = vec![Part::cylinder(
        [0.0, 0.0, half - disc / 2.0],
        LID_RADIUS * s,
        disc / 2.0,
    )];
    let (inner, outer) = ((NECK_RADIUS + SKIRT_CLEARANCE) * s, LID_RADIUS * s);
    let skirt = (NECK_TOP - LID_BOTTOM) * s;
    let width = 2.0 * outer * (PI / SKIRT_SEGMENTS as f64).tan();
    for k in 0..SKIRT_SEGMENTS {
        let a = 2.0 * PI * k as f64 / SKIRT_SEGMENTS as f64;
        let r = (inner + outer) / 2.0;
        let centre = [r * a.cos(), r * a.sin(), -half + skirt / 2.0];
        parts
            .push(Part::cuboid(centre, [(outer - inner) / 2.0, width / 2.0, skirt / 2.0]).yawed(a));
    }
    parts
}

/// `pose` turned anti-clockwise (seen from above) about its own position.
fn turned(pose: &Isometry3<f64>) -> Isometry3<f64> {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), TURN_DEG.to_radians());
    at(pose.translation.vector, turn * pose.rotation)
}

impl Task for OpenJar {
    fn kind(&self) -> TaskKind {
        TaskKind::OpenJar
    }

    fn build(&mut self, scene: &mut Scene, acting: Side, rng: &mut ChaCha8Rng) -> Result<()> {
        let (color_name, color) = sample_color(rng);
        let scale = sample_scale(rng);
        let [x, y] = sample_position(rng, acting, JAR_X, JAR_Y, NEARER_MARGIN, |_, _| true)?;
        let yaw = rng.random_range(-PI..PI);
        scene.variation = format!(
            "jar {color_name}, scale {scale:.3}, at ({x:.3}, {y:.3}), yaw {:.1} deg",
            yaw.to_degrees()
        );
        self.noise = Side::BOTH.map(|_| sample_noise(rng, JAR_NOISE_XY, JAR_NOISE_Z));
        let pose = Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * yaw);
        self.jar = Some(Self::add_jar(
            scene,
            pose,
            scale,
            color,
            self.options.jar_thread,
        ));
        Ok(())
    }

    /// The reference's check: the lid is off and away from the mouth, and
    /// the jar is held (see `jar_held`).
    fn success(&self, scene: &Scene, acting: Side) -> bool {
        let Some(jar) = &self.jar else { return false };
        Self::lid_away(scene, jar) && Self::jar_held(scene, jar, acting.other())
    }

    /// The reference's check, and the lid was unscrewed: turned at least
    /// `THREAD_RELEASE_DEG` anti-clockwise on its seat before it came off.
    fn success_strict(&self, scene: &Scene, acting: Side) -> bool {
        let Some(jar) = &self.jar else { return false };
        self.success(scene, acting) && scene.threads[jar.thread].released
    }

    fn task_object(&self) -> &str {
        "jar"
    }

    fn expert_action(
        &mut self,
        scene: &Scene,
        acting: Side,
        step: usize,
    ) -> Option<KeyframeAction> {
        let mut script = std::mem::take(&mut self.script);
        let action = script.action(scene, step, |k, scene| self.phase(k, scene, acting));
        self.script = script;
        action
    }
}
