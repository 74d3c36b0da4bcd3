//! hand_over_item: the stabilizing arm (the one nearer the cube) picks the cube
//! up and presents it; the acting arm takes it over and the first arm lets go.
//!
//! The stabilizing hand grasps the cube's upper part from above, then turns to
//! point away from the robots, so that the far half of the cube sticks out past
//! its fingertips. The acting hand closes on that free half from above.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Vector3};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::RigidBodyHandle;

use super::common::{
    approaches, at, horizontal_pinch, sample_color, sample_offset, sample_position, shifted, tcp,
    top_down_at, Material, Part, Script, Waypoint, DRAWER_NOISE,
};
use super::{Task, TaskKind};
use crate::arm::Side;
use crate::error::Result;
use crate::scene::{base_pose, Scene};
use crate::sim::KeyframeAction;

/// Half edge of the cube (m): 5 cm, 1.5 cm of slack in the 8 cm hand.
pub const CUBE_HALF: f64 = 0.025;
const CUBE_MATERIAL: Material = Material { density: 500.0, friction: 1.0 };
/// Success: the cube's centre at least this high above the table (m).
pub const MIN_HEIGHT: f64 = 0.2;
/// Where the cube may lie (world x, y ranges, m).
const CUBE_X: [f64; 2] = [0.3, 0.5];
const CUBE_Y: [f64; 2] = [-0.25, 0.25];
/// The cube's centre while it is handed over (world, m).
const HANDOVER: [f64; 3] = [0.45, 0.0, 0.3];
/// How far the cube's centre lies beyond the stabilizing TCP (m): its finger
/// pads then end 6 mm short of the centre.
const STAB_OFFSET: f64 = 0.015;
/// How far beyond the cube's centre the acting TCP closes (m): its 2.2 cm wide
/// fingers then clear the stabilizing fingertips by about 7 mm.
const ACT_OFFSET: f64 = 0.012;
/// Approach distance (m) and the acting arm's final move towards its side.
const APPROACH: f64 = 0.1;
const CARRY: [f64; 2] = [0.1, 0.05];

#[derive(Default)]
pub struct HandOverItem {
    cube: Option<RigidBodyHandle>,
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl HandOverItem {
    /// The expert's phases: the stabilizing arm picks the cube up (its upper
    /// part, from above), lifts it and presents it pointing away from the
    /// robots; the acting arm closes on the free half from above; the
    /// stabilizing arm lets go and backs off; the acting arm carries the cube
    /// towards its side.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        let stab = acting.other();
        let cube = scene.body_pose(self.cube?);
        match k {
            0 => {
                let grasp_point = cube.translation.vector + Vector3::z() * STAB_OFFSET;
                let present_point = Vector3::from(HANDOVER) - Vector3::x() * STAB_OFFSET;
                let mut plans = Vec::new();
                for yaw in [0.0, PI] {
                    for up in [true, false] {
                        let grasp = top_down_at(grasp_point, yaw);
                        let pre = shifted(&grasp, Vector3::z() * APPROACH);
                        let lifted =
                            top_down_at(Vector3::new(grasp_point.x, grasp_point.y, HANDOVER[2]), yaw);
                        let rest = vec![
                            Waypoint::contact(stab, grasp, false, &["cube"]),
                            Waypoint::free(stab, lifted, false),
                            Waypoint::free(stab, at(present_point, horizontal_pinch(0.0, up)), false),
                        ];
                        plans.extend(approaches(stab, &pre, self.noise[stab.index()], rest));
                    }
                }
                Some(plans)
            }
            1 => {
                let out = tcp(scene, stab).rotation * Vector3::z();
                let point = cube.translation.vector + out * ACT_OFFSET;
                let plans = [0.0, PI].iter().flat_map(|&yaw| {
                    let grasp = top_down_at(point, yaw);
                    let pre = shifted(&grasp, Vector3::z() * APPROACH);
                    approaches(
                        acting,
                        &pre,
                        self.noise[acting.index()],
                        vec![Waypoint::contact(acting, grasp, false, &["cube"])],
                    )
                });
                Some(plans.collect())
            }
            2 => {
                let here = tcp(scene, stab);
                let back = shifted(&here, here.rotation * Vector3::z() * -APPROACH);
                Some(vec![vec![
                    Waypoint::free(stab, here, true),
                    Waypoint::contact(stab, back, true, &["cube"]),
                ]])
            }
            3 => {
                let here = tcp(scene, acting);
                let towards = (base_pose(acting).translation.y - here.translation.y).signum();
                let away = shifted(&here, Vector3::new(0.0, towards * CARRY[0], CARRY[1]));
                Some(vec![vec![Waypoint::free(acting, away, false)]])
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
        let color = sample_color(rng);
        let [x, y] = sample_position(rng, acting.other(), CUBE_X, CUBE_Y, 0.05, |_, _| true)?;
        self.noise = [sample_offset(rng, DRAWER_NOISE), sample_offset(rng, DRAWER_NOISE)];
        let pose = Isometry3::translation(x, y, CUBE_HALF);
        let cube = [Part::cuboid([0.0; 3], [CUBE_HALF; 3])];
        self.cube = Some(scene.add_compound("cube", &pose, &cube, CUBE_MATERIAL, color, true));
        Ok(())
    }

    fn success(&self, scene: &Scene, acting: Side) -> bool {
        let Some(cube) = self.cube else { return false };
        scene.held_object(acting) == Some("cube")
            && scene.held_object(acting.other()) != Some("cube")
            && scene.body_pose(cube).translation.z >= MIN_HEIGHT
    }

    fn task_object(&self) -> &str {
        "cube"
    }

    fn expert_action(&mut self, scene: &Scene, acting: Side, step: usize) -> Option<KeyframeAction> {
        let mut script = std::mem::take(&mut self.script);
        let action = script.action(scene, step, |k, scene| self.phase(k, scene, acting));
        self.script = script;
        action
    }
}
