//! put_item_in_drawer: the stabilizing arm opens the cabinet's top drawer and
//! keeps holding it; the acting arm picks the item up from the table and drops
//! it into the drawer.
//!
//! The cabinet is open_drawer's, with drawers that run smoothly: their
//! friction is well below the carcass's sliding friction, so the unheld
//! cabinet stays put while the top drawer is pulled. Each object lies nearer
//! the arm that needs it: the cabinet nearer the stabilizing arm, the item
//! nearer the acting arm; so neither arm reaches across the other.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::RigidBodyHandle;

use super::common::{
    approaches, sample_offset, sample_position, sample_scale, shifted, top_down_at, yaw_of, Material, Part,
    Script, Waypoint, DRAWER_NOISE,
};
use super::open_drawer::{Cabinet, Drawer, CABINET_DEPTH, CABINET_HEIGHT, CABINET_WIDTH, DRAWER_TRAVEL};
use super::{Task, TaskKind};
use crate::arm::Side;
use crate::error::Result;
use crate::scene::Scene;
use crate::sim::KeyframeAction;

/// Half edge of the item, a small cube (m).
pub const ITEM_HALF: f64 = 0.02;
const ITEM_MATERIAL: Material = Material { density: 500.0, friction: 1.0 };
const ITEM_COLOR: [f32; 3] = [0.15, 0.45, 0.9];
/// Drawer friction of this task (N): a smooth drawer, far below the ~22 N it
/// takes to slide the cabinet.
pub const SMOOTH_DRAWER_FRICTION: f64 = 5.0;
/// Where the cabinet stands (world x of its footprint centre, m): farther
/// than in open_drawer, so that the opened drawer, the hand holding it and
/// the item's drop point are not crowded against the robots' bases (nobody
/// reaches its top here).
const CABINET_X: [f64; 2] = [0.58, 0.66];
/// Where the item may lie (world x, y ranges, m), and its clearance (m) from
/// the cabinet and from the region the opened drawer and the hand on it
/// sweep: the acting hand spans 10 cm to either side of its fingers, and its
/// forearm must come down beside the opened drawer, not over it.
const ITEM_X: [f64; 2] = [0.4, 0.56];
const ITEM_Y: [f64; 2] = [-0.36, 0.36];
const ITEM_CLEARANCE: f64 = 0.15;
/// How far in front of a fully open drawer its handle and the hand on it reach (m).
const PULLING_HAND: f64 = 0.12;
/// How far the expert opens the top drawer (m, at scale 1).
const PULL: f64 = 0.15;
/// Approach distance above the item (m), carrying height above the cabinet
/// top (m) and the drop height above the drawer floor (item bottom, m).
const APPROACH: f64 = 0.1;
const CARRY: f64 = 0.1;
const DROP: f64 = 0.035;

#[derive(Default)]
pub struct PutItemInDrawer {
    cabinet: Option<Cabinet>,
    item: Option<RigidBodyHandle>,
    noise: [Vector3<f64>; 2],
    script: Script,
}

impl PutItemInDrawer {
    /// Whether an item at (x, y) leaves room for the cabinet, the opened drawer
    /// and the hand pulling it.
    fn clear_of_cabinet(cabinet: &Isometry3<f64>, scale: f64, x: f64, y: f64) -> bool {
        let p = cabinet.inverse_transform_point(&Point3::new(x, y, 0.0));
        let front = (CABINET_DEPTH / 2.0 + DRAWER_TRAVEL) * scale + PULLING_HAND;
        let back = -CABINET_DEPTH * scale / 2.0 - ITEM_CLEARANCE;
        let half_width = CABINET_WIDTH * scale / 2.0 + ITEM_CLEARANCE;
        !(p.x > back && p.x < front && p.y.abs() < half_width)
    }

    /// The expert's phases: the stabilizing arm opens the top drawer and
    /// keeps holding it; then the acting arm picks the item up (from above, at
    /// one of the cube's four yaws), carries it over the drawer at that yaw,
    /// lowers it, lets go and backs off upwards.
    fn phase(&self, k: usize, scene: &Scene, acting: Side) -> Option<Vec<Vec<Waypoint>>> {
        let cabinet = self.cabinet.as_ref()?;
        let s = cabinet.scale;
        match k {
            0 => {
                let stab = acting.other();
                Some(cabinet.handle_plans(scene, stab, Drawer::Top, self.noise[stab.index()], PULL * s))
            }
            1 => {
                let item = scene.body_pose(self.item?);
                let drop = cabinet.exposed_floor_point(scene, Drawer::Top, ITEM_HALF + DROP).coords;
                let carry_z = CABINET_HEIGHT * s + CARRY;
                let item_yaw = yaw_of(&item.rotation);
                let plans = (0..4).flat_map(|k| {
                    let yaw = item_yaw + k as f64 * FRAC_PI_2;
                    let grasp = top_down_at(item.translation.vector, yaw);
                    let pre = shifted(&grasp, Vector3::z() * APPROACH);
                    let release = top_down_at(drop, yaw);
                    let raised = |p: &Isometry3<f64>| shifted(p, Vector3::z() * (carry_z - p.translation.z));
                    let rest = vec![
                        Waypoint::contact(acting, grasp, false, &["item"]),
                        Waypoint::free(acting, raised(&grasp), false),
                        Waypoint::free(acting, raised(&release), false),
                        Waypoint::contact(acting, release, true, &["item", "drawer_top"]),
                        Waypoint::contact(
                            acting,
                            shifted(&release, Vector3::z() * APPROACH),
                            true,
                            &["item", "drawer_top"],
                        ),
                    ];
                    approaches(acting, &pre, self.noise[acting.index()], rest)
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
        let (x, y, yaw) = Cabinet::sample_placement(rng, CABINET_X, acting.other(), acting)?;
        let cabinet = Cabinet::build(scene, x, y, yaw, scale, SMOOTH_DRAWER_FRICTION);
        let frame = cabinet.pose(scene);
        let [ix, iy] = sample_position(rng, acting, ITEM_X, ITEM_Y, 0.05, |x, y| {
            Self::clear_of_cabinet(&frame, scale, x, y)
        })?;
        let item_yaw = rng.random_range(-FRAC_PI_4..FRAC_PI_4);
        let pose = Isometry3::new(Vector3::new(ix, iy, ITEM_HALF), Vector3::z() * item_yaw);
        let cube = [Part::cuboid([0.0; 3], [ITEM_HALF; 3])];
        self.item = Some(scene.add_compound("item", &pose, &cube, ITEM_MATERIAL, ITEM_COLOR, true));
        self.noise = [sample_offset(rng, DRAWER_NOISE), sample_offset(rng, DRAWER_NOISE)];
        self.cabinet = Some(cabinet);
        Ok(())
    }

    fn success(&self, scene: &Scene, _acting: Side) -> bool {
        let (Some(cabinet), Some(item)) = (&self.cabinet, self.item) else { return false };
        let centre = Point3::from(scene.body_pose(item).translation.vector);
        cabinet.in_drawer(scene, Drawer::Top, &centre)
    }

    fn task_object(&self) -> &str {
        "cabinet"
    }

    fn expert_action(&mut self, scene: &Scene, acting: Side, step: usize) -> Option<KeyframeAction> {
        let mut script = std::mem::take(&mut self.script);
        let action = script.action(scene, step, |k, scene| self.phase(k, scene, acting));
        self.script = script;
        action
    }
}
