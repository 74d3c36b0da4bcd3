//! hand_over_item: the stabilizing arm (the one nearer the cube) picks the
//! cube up from above, lifts it and turns its hand horizontal, pointing at
//! the acting arm; the acting arm comes in horizontally from the other side,
//! closes on the cube and retracts with it.
//!
//! As in the reference, the cube (6 cm, 2.2 g) is not graspable: both hands
//! hold it by their fingers' 70 N squeeze and friction. The stabilizing hand
//! pinches two side faces; the acting hand, turned a quarter about its axis,
//! pinches the top and bottom faces, so the two pairs of fingers do not meet.

use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::RigidBodyHandle;

use super::common::{
    at, sample_color, sample_position, shifted, vertical_pinch, Material, Part, Script, Waypoint,
};
use super::{Task, TaskKind};
use crate::action::KeyframeAction;
use crate::arm::Side;
use crate::error::Result;
use crate::scene::{base_pose, Scene};

/// Half edge of the cube (m) and its mass (kg): the reference's 6 cm, 2.2 g.
pub const CUBE_HALF: f64 = 0.03;
pub const CUBE_MASS: f64 = 0.015;
const CUBE_FRICTION: f64 = 0.8;
/// The strict check: the cube's centre at least this high above the table (m).
pub const MIN_HEIGHT: f64 = 0.2;
/// Where the cube may lie (world x, y ranges, m); it lies nearer the
/// stabilizing arm by `NEARER_MARGIN`.
pub const CUBE_X: [f64; 2] = [0.3, 0.5];
pub const CUBE_Y: [f64; 2] = [-0.25, 0.25];
const NEARER_MARGIN: f64 = 0.05;
/// The reference's motion (m): the stabilizing arm lifts the cube this far,
/// the acting arm approaches from this far and retracts this far.
pub const LIFT: f64 = 0.25;
const APPROACH: f64 = 0.1;
pub const RETRACT: f64 = 0.169;
/// The reference's success box: a cube of this half-width (m) around the
/// cube's centre at the acting arm's retract pose.
pub const SUCCESS_BOX_HALF: f64 = 0.02;
/// Whether the expert's stabilizing hand lets go once the acting hand holds
/// the cube. The reference's never opens; ours must (`docs/tasks.md`: with
/// the same grip and friction on both hands, pulling the cube out of a closed
/// hand is a tie that our measurements lost).
const STABILIZING_HAND_OPENS: bool = true;

#[derive(Default)]
pub struct HandOverItem {
    cube: Option<RigidBodyHandle>,
    /// Centre of the success box (world), fixed at build.
    goal: Vector3<f64>,
    script: Script,
}

/// The unit y direction (+-1) from the cube towards the acting arm's base.
fn towards(acting: Side, y: f64) -> f64 {
    (base_pose(acting).translation.y - y).signum()
}

/// A hand pointing along `z` with its fingers closing along `y`.
fn hand(y: Vector3<f64>, z: Vector3<f64>) -> UnitQuaternion<f64> {
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

impl HandOverItem {
    /// The reference's six keyframes: the stabilizing arm's pre-grasp above
    /// the cube, its grasp (fingers across x), the lift and turn to point at
    /// the acting arm (two keyframes where the arm cannot do both along one
    /// straight line); the acting arm's pre-grasp (pointing back, fingers
    /// vertical), its grasp and its retract. With `STABILIZING_HAND_OPENS`,
    /// the stabilizing hand opens in place before the retract.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        let stab = acting.other();
        let cube = scene.body_pose(self.cube?).translation.vector;
        let d = towards(acting, cube.y);
        match k {
            0 => {
                // Lift and turn in one straight move where IK follows it; else
                // lift, then turn (a joint-space path would first press the
                // held cube into the table).
                let plans = [1.0, -1.0].iter().flat_map(|&sx| {
                    let grasp = at(cube, hand(Vector3::x() * sx, -Vector3::z()));
                    let up = cube + Vector3::z() * LIFT;
                    let lifted = at(up, hand(Vector3::x() * sx, -Vector3::z()));
                    let turned = at(up, hand(Vector3::x() * sx, Vector3::y() * d));
                    let start = vec![
                        Waypoint::free(stab, shifted(&grasp, Vector3::z() * APPROACH), true),
                        Waypoint::contact(stab, grasp, false, &["cube"]),
                    ];
                    let mut one = start.clone();
                    one.push(Waypoint::free(stab, turned, false).straight());
                    let mut two = start;
                    two.push(Waypoint::free(stab, lifted, false).straight());
                    two.push(Waypoint::free(stab, turned, false).straight());
                    [one, two]
                });
                Some(plans.collect())
            }
            1 => {
                let yaw = (-d).atan2(0.0);
                let plans = [true, false].iter().map(|&up| {
                    let grasp = at(cube, vertical_pinch(yaw, up));
                    vec![
                        Waypoint::free(acting, shifted(&grasp, Vector3::y() * d * APPROACH), true),
                        Waypoint::contact(acting, grasp, false, &["cube"]),
                    ]
                });
                Some(plans.collect())
            }
            2 if STABILIZING_HAND_OPENS => {
                let here = scene.arm(stab).tcp_world(&scene.world);
                Some(vec![vec![Waypoint::free(stab, here, true)]])
            }
            k if k == 2 + STABILIZING_HAND_OPENS as usize => {
                let here = scene.arm(acting).tcp_world(&scene.world);
                let retract = shifted(&here, Vector3::y() * d * RETRACT);
                Some(vec![vec![Waypoint::contact(
                    acting,
                    retract,
                    false,
                    &["cube"],
                )]])
            }
            _ => None,
        }
    }
}

impl Task for HandOverItem {
    fn kind(&self) -> TaskKind {
        TaskKind::HandOverItem
    }

    fn build(&mut self, scene: &mut Scene, acting: Side, rng: &mut ChaCha8Rng) -> Result<()> {
        let (color_name, color) = sample_color(rng);
        let [x, y] = sample_position(
            rng,
            acting.other(),
            CUBE_X,
            CUBE_Y,
            NEARER_MARGIN,
            |_, _| true,
        )?;
        scene.variation = format!("cube {color_name}, at ({x:.3}, {y:.3})");
        let pose = Isometry3::translation(x, y, CUBE_HALF);
        let cube = [Part::cuboid([0.0; 3], [CUBE_HALF; 3])];
        let material = Material {
            density: CUBE_MASS / cube[0].volume(),
            friction: CUBE_FRICTION,
        };
        self.cube = Some(scene.add_compound("cube", &pose, &cube, material, color, false));
        self.goal = Vector3::new(x, y + towards(acting, y) * RETRACT, CUBE_HALF + LIFT);
        Ok(())
    }

    /// The reference's check: the cube's centre inside the success box at
    /// the acting arm's retract pose (`RETRACT` from the hand-over point
    /// towards the acting arm, the hand-over point `LIFT` above where the
    /// cube lay).
    fn success(&self, scene: &Scene, _acting: Side) -> bool {
        let Some(cube) = self.cube else { return false };
        let p = scene.body_pose(cube).translation.vector;
        (p - self.goal).iter().all(|v| v.abs() <= SUCCESS_BOX_HALF)
    }

    /// The reference's check, and the cube was handed over: the acting hand
    /// holds it, the stabilizing one does not, at least `MIN_HEIGHT` up.
    fn success_strict(&self, scene: &Scene, acting: Side) -> bool {
        let Some(cube) = self.cube else { return false };
        self.success(scene, acting)
            && scene.held_object(acting) == Some("cube")
            && scene.held_object(acting.other()) != Some("cube")
            && scene.body_pose(cube).translation.z >= MIN_HEIGHT
    }

    fn task_object(&self) -> &str {
        "cube"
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
