//! open_jar: the stabilizing arm grasps the jar from the side, the acting arm
//! grasps the lid from above, unscrews it anti-clockwise and lifts it off.
//!
//! Thread model: the lid sits on the jar on a revolute joint about the jar's
//! axis, with friction (a zero-velocity motor of bounded torque) and limits
//! [0, `THREAD_STOP_DEG`]: 0 is screwed tight, so it cannot turn clockwise.
//! Once the lid has been turned `THREAD_RELEASE_DEG` anti-clockwise relative
//! to the jar, `after_keyframe` removes the joint: the lid is off the thread and
//! rests on the jar mouth, free to be lifted.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Vector;
use rapier3d::prelude::{ImpulseJointHandle, RevoluteJointBuilder, RigidBodyHandle};

use super::common::{
    approaches, at, horizontal_pinch, sample_color, sample_offset, sample_position, sample_scale, shifted,
    top_down_at, yaw_of, Material, Part, Script, Waypoint, JAR_NOISE,
};
use super::{Task, TaskKind};
use crate::arm::Side;
use crate::error::Result;
use crate::scene::{base_pose, Scene};
use crate::sim::KeyframeAction;

/// Jar body and lid at scale 1 (m). The lid (6.2 cm) leaves 9 mm on each side
/// of the Panda's 8 cm finger opening; the body is slimmer so that fingers
/// closing on the lid clear it.
pub const JAR_RADIUS: f64 = 0.027;
pub const JAR_HEIGHT: f64 = 0.1;
pub const LID_RADIUS: f64 = 0.031;
pub const LID_HEIGHT: f64 = 0.022;
/// The side grasp closes this high up the jar body (fraction of its height):
/// a level hand needs its TCP 6 cm above the table, or its wrist (link 7, a
/// 4.5 cm radius cylinder around the hand axis) hits the table.
const GRASP_HEIGHT: f64 = 0.65;
/// The lid grasp puts the TCP this far above the lid's lower edge (m): the
/// finger pads reach 9 mm beyond the TCP, so they end 3 mm above the jar rim.
const FINGERTIP_CLEARANCE: f64 = 0.012;
/// Glass-like jar and plastic lid densities (kg/m^3): about 0.23 kg and 0.06 kg.
const JAR_MATERIAL: Material = Material { density: 1000.0, friction: 1.0 };
const LID_MATERIAL: Material = Material { density: 900.0, friction: 1.0 };
/// Anti-clockwise turn after which the thread lets go of the lid (deg).
pub const THREAD_RELEASE_DEG: f64 = 90.0;
/// The joint's end stop (deg), so that the measured angle stays unambiguous.
pub const THREAD_STOP_DEG: f64 = 120.0;
/// Friction torque of the thread (N m): the lid does not spin when brushed,
/// yet the jar resting on the table (not held) turns with it.
pub const THREAD_FRICTION: f32 = 0.15;
/// The lid counts as removed once its centre is this far from its seat (m).
pub const LID_AWAY_DISTANCE: f64 = 0.05;

/// Where the jar may be placed (world x, y ranges, m).
const JAR_X: [f64; 2] = [0.35, 0.5];
const JAR_Y: [f64; 2] = [-0.15, 0.15];
/// The expert's turn: past the release angle, short of the stop (deg).
const TURN_DEG: f64 = THREAD_RELEASE_DEG + 10.0;
/// Approach distances (m): the side grasp backs off horizontally, the lid
/// grasp from above.
const APPROACH: f64 = 0.1;
const LIFT: f64 = 0.12;
/// Lid grasp yaws the expert considers (the lid is round; the wrist is not).
const LID_YAW_CANDIDATES: usize = 8;

/// The episode's objects.
struct Jar {
    jar: RigidBodyHandle,
    lid: RigidBodyHandle,
    /// The thread; `None` once the lid is off it.
    thread: Option<ImpulseJointHandle>,
    scale: f64,
}

impl Jar {
    /// The lid centre's position when screwed on, in the jar frame.
    fn seat(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, (JAR_HEIGHT + LID_HEIGHT / 2.0) * self.scale)
    }
}

#[derive(Default)]
pub struct OpenJar {
    jar: Option<Jar>,
    /// Start-state noise of each arm's first waypoint (index: `Side::index`).
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl OpenJar {
    fn add_jar(scene: &mut Scene, xy: [f64; 2], scale: f64, color: [f32; 3]) -> Jar {
        let (r, h) = (JAR_RADIUS * scale, JAR_HEIGHT * scale);
        let pose = Isometry3::translation(xy[0], xy[1], 0.0);
        let body = [Part::cylinder([0.0, 0.0, h / 2.0], r, h / 2.0)];
        let jar = scene.add_compound("jar", &pose, &body, JAR_MATERIAL, color, true);
        let (lr, lh) = (LID_RADIUS * scale, LID_HEIGHT * scale);
        let seat = h + lh / 2.0;
        let lid_pose = pose * Isometry3::translation(0.0, 0.0, seat);
        let lid = scene.add_compound(
            "lid",
            &lid_pose,
            &[Part::cylinder([0.0; 3], lr, lh / 2.0)],
            LID_MATERIAL,
            color,
            true,
        );
        let thread = RevoluteJointBuilder::new(Vector::Z)
            .local_anchor1(Vector::new(0.0, 0.0, seat as f32))
            .local_anchor2(Vector::ZERO)
            .limits([0.0, THREAD_STOP_DEG.to_radians() as f32])
            .motor_velocity(0.0, 1e4)
            .motor_max_force(THREAD_FRICTION)
            .contacts_enabled(false);
        let thread = scene.world.impulse_joints.insert(jar, lid, thread, true);
        Jar { jar, lid, thread: Some(thread), scale }
    }

    /// Anti-clockwise angle of the lid on the jar (rad).
    fn lid_angle(scene: &Scene, jar: &Jar) -> f64 {
        let rel = scene.body_pose(jar.jar).rotation.inverse() * scene.body_pose(jar.lid).rotation;
        yaw_of(&rel)
    }

    /// The expert's phases: the stabilizing arm grasps the jar body from the
    /// side (approached horizontally from its base; knuckle up or down), then
    /// the acting arm grasps the lid from above (at a yaw that leaves its
    /// wrist room for the whole turn), turns it and lifts it off.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        let jar = self.jar.as_ref()?;
        match k {
            0 => {
                let stab = acting.other();
                let centre = scene.body_pose(jar.jar).translation.vector
                    + Vector3::new(0.0, 0.0, JAR_HEIGHT * jar.scale * GRASP_HEIGHT);
                let base = base_pose(stab).translation.vector;
                let yaw = (centre.y - base.y).atan2(centre.x - base.x);
                let back = Vector3::new(-yaw.cos(), -yaw.sin(), 0.0);
                // The noise never brings the level hand nearer the (tippy) jar.
                let noise = self.noise[stab.index()];
                let noise = noise - back * (2.0 * noise.dot(&back)).min(0.0);
                let plans = [true, false].iter().flat_map(|&up| {
                    let grasp = at(centre, horizontal_pinch(yaw, up));
                    approaches(
                        stab,
                        &shifted(&grasp, back * APPROACH),
                        noise,
                        vec![Waypoint::contact(stab, grasp, false, &["jar"])],
                    )
                });
                Some(plans.collect())
            }
            1 => {
                let lid_half = LID_HEIGHT * jar.scale / 2.0;
                let centre = scene.body_pose(jar.lid).translation.vector
                    + Vector3::z() * (FINGERTIP_CLEARANCE - lid_half);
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
                    approaches(
                        acting,
                        &shifted(&grasp, Vector3::z() * APPROACH),
                        self.noise[acting.index()],
                        rest,
                    )
                });
                Some(plans.collect())
            }
            _ => None,
        }
    }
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
        let color = sample_color(rng);
        let scale = sample_scale(rng);
        let xy = sample_position(rng, acting, JAR_X, JAR_Y, 0.02, |_, _| true)?;
        self.noise = [sample_offset(rng, JAR_NOISE), sample_offset(rng, JAR_NOISE)];
        self.jar = Some(Self::add_jar(scene, xy, scale, color));
        Ok(())
    }

    fn success(&self, scene: &Scene, _acting: Side) -> bool {
        let Some(jar) = &self.jar else { return false };
        let lid = Point3::from(scene.body_pose(jar.lid).translation.vector);
        let lid_in_jar = scene.body_pose(jar.jar).inverse_transform_point(&lid);
        let lid_away = jar.thread.is_none() && (lid_in_jar.coords - jar.seat()).norm() > LID_AWAY_DISTANCE;
        lid_away && Side::BOTH.iter().any(|&s| scene.held_object(s) == Some("jar"))
    }

    fn task_object(&self) -> &str {
        "jar"
    }

    fn expert_action(&mut self, scene: &Scene, acting: Side, step: usize) -> Option<KeyframeAction> {
        let mut script = std::mem::take(&mut self.script);
        let action = script.action(scene, step, |k, scene| self.phase(k, scene, acting));
        self.script = script;
        action
    }

    fn after_keyframe(&mut self, scene: &mut Scene) {
        let Some(jar) = &mut self.jar else { return };
        let Some(thread) = jar.thread else { return };
        if Self::lid_angle(scene, jar) >= THREAD_RELEASE_DEG.to_radians() {
            scene.world.impulse_joints.remove(thread, true);
            jar.thread = None;
        }
    }
}
