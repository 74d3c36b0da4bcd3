//! put_item_in_drawer: the stabilizing arm opens the cabinet's top drawer and
//! keeps holding its handle; the acting arm picks the item up from the
//! cabinet top and puts it into the drawer.
//!
//! The cabinet is open_drawer's, with drawers that run smoothly: their
//! friction is well below the carcass's sliding friction, so the unheld
//! cabinet stays put while the top drawer is pulled. As in the reference,
//! the item (a 4 cm cube of 64 g) rests on the cabinet top at a fixed offset,
//! is registered graspable, and the cabinet's front turns towards the
//! stabilizing arm (the yaw sign flipped relative to open_drawer).

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Vector3};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::RigidBodyHandle;

use super::common::{
    approaches, at, cheapest_feasible, noise_phase, pitched_down, sample_noise, sample_scale,
    shifted, top_down_at, Material, Part, Script, Waypoint, DRAWER_NOISE_XY, DRAWER_NOISE_Z,
};
use super::open_drawer::{Cabinet, Drawer};
use super::{Task, TaskKind};
use crate::action::KeyframeAction;
use crate::arm::Side;
use crate::error::Result;
use crate::scene::Scene;

/// Half edge of the item, a 4 cm cube (m), and its mass (kg): the reference's.
pub const ITEM_HALF: f64 = 0.02;
pub const ITEM_MASS: f64 = 0.064;
const ITEM_FRICTION: f64 = 0.8;
const ITEM_COLOR: [f32; 3] = [0.15, 0.45, 0.9];
/// Where the item rests on the cabinet top (cabinet frame x, y at scale 1, m):
/// towards the front, where the acting hand reaches it from above.
pub const ITEM_ON_TOP: [f64; 2] = [0.1, 0.0];
/// Drawer friction of this task (N): a smooth drawer, far below the ~52 N it
/// takes to slide the cabinet.
pub const SMOOTH_DRAWER_FRICTION: f64 = 5.0;
/// Where the cabinet stands (world x, y of its footprint centre, m): farther
/// than in open_drawer, so that the hand opening the top drawer 17 cm stays
/// clear of its arm's base, and nearer the middle, so that the acting hand
/// reaches the item on the top from either side.
pub const CABINET_X: [f64; 2] = [0.62, 0.70];
pub const CABINET_Y: [f64; 2] = [-0.06, 0.06];
/// The reference's acting-arm start noise: xy +-1.25 cm (no height noise).
const ACTING_NOISE_XY: f64 = 0.0125;
/// How far the expert opens the top drawer (m, at scale 1): the reference's
/// ~0.17 m of exposed floor.
pub const PULL: f64 = 0.17;
/// Approach distance above the item (m), carrying height above the cabinet
/// top (item bottom, m) and the release height above the drawer's walls
/// (item bottom, m): the item drops into the drawer from there.
const APPROACH: f64 = 0.06;
const CARRY: f64 = 0.02;
const RELEASE: f64 = 0.02;
/// Tilts of the item grasp the expert considers (rad): a hand leaning away
/// from the robots reaches farther at the cabinet top's height.
const GRASP_PITCHES: [f64; 3] = [0.0, 0.45, 0.7];

/// Which way up the stabilizing hand grasps the top handle where it can
/// (`Cabinet::handle_plans_one_way_up`; true: the hand's y axis up), per arm
/// (left, right): mirror images, the ways each arm's cheapest grasp took most
/// often. The two ways up are one grasp with the fingers swapped, and the
/// cheapest of both flipped the hand 180 degrees from one placement to the
/// next (3 of 5 left-arm training demos upright, 2 upside down), a label
/// that 10 demos cannot teach; the preference keeps the expert at 98 % of
/// seeds 0-199, as the cheapest of all (`docs/results.md`, "Put item's
/// handle grasp").
const HANDLE_WAY_UP: [bool; 2] = [true, false];

#[derive(Default)]
pub struct PutItemInDrawer {
    cabinet: Option<Cabinet>,
    item: Option<RigidBodyHandle>,
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl PutItemInDrawer {
    /// The expert: both noise moves; the stabilizing arm closes its fingers
    /// on the top handle and pulls the drawer open, and keeps holding it;
    /// then the acting arm takes the item from the cabinet top (from above,
    /// fingers across the drawer's width, either way round), raises it over
    /// the top, carries it over the drawer's exposed floor, lowers it into
    /// the drawer, lets go and backs off upwards.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        if let Some(p) = noise_phase(k, scene, acting, &self.noise) {
            return Some(p);
        }
        let cabinet = self.cabinet.as_ref()?;
        let s = cabinet.scale;
        match k {
            2 => {
                // The arm's way up where any approach that way up is feasible (the cheapest
                // of them), else the cheapest of all.
                let side = acting.other();
                let up = HANDLE_WAY_UP[side.index()];
                let mut preferred =
                    cabinet.handle_plans_one_way_up(scene, side, Drawer::Top, PULL * s, up);
                match cheapest_feasible(scene, &preferred) {
                    Some(i) => Some(vec![preferred.swap_remove(i)]),
                    None => Some(cabinet.handle_plans(scene, side, Drawer::Top, PULL * s)),
                }
            }
            3 => {
                let item = scene.body_pose(self.item?);
                let frame = cabinet.pose(scene);
                let along = frame.rotation * Vector3::x();
                let cabinet_yaw = along.y.atan2(along.x);
                let above_walls = cabinet.wall_height() + ITEM_HALF + RELEASE;
                let drop = cabinet
                    .exposed_floor_point(scene, Drawer::Top, above_walls)
                    .coords;
                let carry_z = frame.translation.z + cabinet.top() + ITEM_HALF + CARRY;
                let away = frame.rotation * -Vector3::x();
                let choices = [0.0, PI]
                    .into_iter()
                    .flat_map(|turn| GRASP_PITCHES.map(move |p| (turn, p)));
                let plans = choices.flat_map(|(turn, pitch)| {
                    let yaw = cabinet_yaw + turn;
                    let grasp = at(item.translation.vector, pitched_down(yaw, pitch, away));
                    let pre = shifted(&grasp, Vector3::z() * APPROACH);
                    let release = top_down_at(drop, yaw);
                    let raised =
                        |p: &Isometry3<f64>| shifted(p, Vector3::z() * (carry_z - p.translation.z));
                    let rest = vec![
                        Waypoint::contact(acting, grasp, false, &["item"]),
                        Waypoint::contact(acting, raised(&grasp), false, &["item", "cabinet"]),
                        Waypoint::free(acting, raised(&release), false),
                        Waypoint::free(acting, release, true),
                        Waypoint::contact(
                            acting,
                            shifted(&release, Vector3::z() * APPROACH),
                            true,
                            &["item", "drawer_top"],
                        ),
                    ];
                    approaches(acting, &pre, rest)
                });
                Some(plans.collect())
            }
            _ => None,
        }
    }
}

impl Task for PutItemInDrawer {
    fn kind(&self) -> TaskKind {
        TaskKind::PutItemInDrawer
    }

    fn build(&mut self, scene: &mut Scene, acting: Side, rng: &mut ChaCha8Rng) -> Result<()> {
        let scale = sample_scale(rng);
        // The front turns towards the stabilizing arm, which opens the drawer.
        let (x, y, yaw) = Cabinet::sample_placement(rng, CABINET_X, CABINET_Y, acting.other());
        scene.variation = format!(
            "cabinet scale {scale:.3}, at ({x:.3}, {y:.3}), yaw {:.1} deg",
            yaw.to_degrees()
        );
        let cabinet = Cabinet::build(scene, x, y, yaw, scale, SMOOTH_DRAWER_FRICTION);
        let frame = cabinet.pose(scene);
        let [ix, iy] = ITEM_ON_TOP.map(|v| v * scale);
        let pose = frame * Isometry3::translation(ix, iy, cabinet.top() + ITEM_HALF);
        let cube = [Part::cuboid([0.0; 3], [ITEM_HALF; 3])];
        let material = Material {
            density: ITEM_MASS / cube[0].volume(),
            friction: ITEM_FRICTION,
        };
        self.item = Some(scene.add_compound("item", &pose, &cube, material, ITEM_COLOR, true));
        let mut noise = [Vector3::zeros(); 2];
        noise[acting.other().index()] = sample_noise(rng, DRAWER_NOISE_XY, DRAWER_NOISE_Z);
        noise[acting.index()] = sample_noise(rng, ACTING_NOISE_XY, [0.0, 0.0]);
        self.noise = noise;
        self.cabinet = Some(cabinet);
        Ok(())
    }

    /// The reference's check: the item's centre inside the top drawer's box.
    fn success(&self, scene: &Scene, _acting: Side) -> bool {
        let (Some(cabinet), Some(item)) = (&self.cabinet, self.item) else {
            return false;
        };
        let centre = Point3::from(scene.body_pose(item).translation.vector);
        cabinet.in_drawer(scene, Drawer::Top, &centre)
    }

    /// The reference's check, and the item lies there by itself: no hand holds it.
    fn success_strict(&self, scene: &Scene, acting: Side) -> bool {
        self.success(scene, acting)
            && Side::BOTH
                .iter()
                .all(|&s| scene.held_object(s) != Some("item"))
    }

    fn task_object(&self) -> &str {
        "cabinet"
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
