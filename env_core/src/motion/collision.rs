//! Collision queries of one arm at hypothetical configurations against the scene as it is.

use rapier3d::math::Pose;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query;
use rapier3d::prelude::{ColliderHandle, SharedShape};

use super::{lerp, max_abs_diff, MotionConfig};
use crate::arm::{Side, HAND};
use crate::convert::{from_pose, to_pose};
use crate::kinematics::JointVector;
use crate::scene::Scene;

/// Collision queries for one arm at hypothetical configurations, against the
/// rest of the scene (table, objects, the other arm) as it is now.
pub struct CollisionChecker<'a> {
    scene: &'a Scene,
    side: Side,
    /// (link index, shape, pose in link frame) of the arm's colliders.
    shapes: Vec<(usize, SharedShape, Pose)>,
    /// Shapes of a held object, in the hand frame.
    held: Vec<(SharedShape, Pose)>,
    obstacles: Vec<(ColliderHandle, Pose, SharedShape, Aabb)>,
    finger: f64,
    /// Shapes closer than this (m) count as colliding (the table: `table_clearance`).
    clearance: f64,
    table_clearance: f64,
}

impl<'a> CollisionChecker<'a> {
    /// A checker that keeps `cfg`'s clearances (m) from everything.
    pub fn new(scene: &'a Scene, side: Side, cfg: &MotionConfig) -> Self {
        Self {
            clearance: cfg.clearance,
            table_clearance: cfg.table_clearance,
            ..Self::allowing(scene, side, &[])
        }
    }

    /// A checker (of contact, no clearance) that also lets the arm touch the
    /// named objects: what a move that ignores collisions may touch (the part
    /// it grasps), and no more.
    pub fn allowing(scene: &'a Scene, side: Side, allowed: &[&str]) -> Self {
        let arm = scene.arm(side);
        let world = &scene.world;
        let mut excluded: Vec<ColliderHandle> = arm.colliders.iter().map(|c| c.handle).collect();
        for o in scene
            .objects
            .iter()
            .filter(|o| allowed.contains(&o.name.as_str()))
        {
            excluded.extend(&o.colliders);
        }
        // The base (link 0) never moves and rests on the table: not checked.
        let shapes = arm
            .colliders
            .iter()
            .filter(|c| c.link > 0)
            .map(|c| {
                let co = &world.colliders[c.handle];
                (
                    c.link,
                    co.shared_shape().clone(),
                    co.position_wrt_parent().copied().unwrap_or_default(),
                )
            })
            .collect();
        let mut held = Vec::new();
        // What the hand holds (attached, or squeezed by friction) moves with it.
        if let Some(body) = scene.held_body(side) {
            let hand = arm.hand_pose(world);
            for (h, co) in world.colliders.iter() {
                if co.parent() == Some(body) {
                    let rel = hand.inverse() * from_pose(co.position());
                    held.push((co.shared_shape().clone(), to_pose(&rel)));
                    excluded.push(h);
                }
            }
        }
        let finger = arm.fingers(world).iter().sum::<f64>() / 2.0;
        // Everything else is frozen while this arm plans: snapshot it once.
        let obstacles = world
            .colliders
            .iter()
            .filter(|(h, _)| !excluded.contains(h))
            .map(|(h, co)| {
                (
                    h,
                    *co.position(),
                    co.shared_shape().clone(),
                    co.compute_aabb(),
                )
            })
            .collect();
        Self {
            scene,
            side,
            shapes,
            held,
            obstacles,
            finger,
            clearance: 0.0,
            table_clearance: 0.0,
        }
    }

    /// Name of what the arm would hit at `q`, if anything.
    pub fn collision_at(&self, q: &JointVector) -> Option<String> {
        let arm = self.scene.arm(self.side);
        let poses = arm.link_poses_at(q, self.finger);
        let hand = to_pose(&poses[HAND]);
        let shapes = self
            .shapes
            .iter()
            .map(|(link, shape, local)| (to_pose(&poses[*link]) * *local, shape))
            .chain(
                self.held
                    .iter()
                    .map(|(shape, local)| (hand * *local, shape)),
            );
        for (pose, shape) in shapes {
            let aabb = shape.compute_aabb(&pose).loosened(self.clearance as f32);
            for (h, obstacle_pose, obstacle, obstacle_aabb) in &self.obstacles {
                if !aabb.intersects(obstacle_aabb) {
                    continue;
                }
                let clearance = if *h == self.scene.table {
                    self.table_clearance
                } else {
                    self.clearance
                };
                let hit = if clearance > 0.0 {
                    let c = query::contact(
                        &pose,
                        shape.as_ref(),
                        obstacle_pose,
                        obstacle.as_ref(),
                        clearance as f32,
                    );
                    c.is_ok_and(|c| c.is_some())
                } else {
                    query::intersection_test(
                        &pose,
                        shape.as_ref(),
                        obstacle_pose,
                        obstacle.as_ref(),
                    )
                    .is_ok_and(|h| h.intersecting)
                };
                if hit {
                    return Some(self.describe(*h));
                }
            }
        }
        None
    }

    fn describe(&self, h: ColliderHandle) -> String {
        let scene = self.scene;
        if h == scene.table {
            return "the table".into();
        }
        if scene
            .arm(self.side.other())
            .colliders
            .iter()
            .any(|c| c.handle == h)
        {
            return format!("the {} arm", self.side.other().name());
        }
        scene
            .objects
            .iter()
            .find(|o| o.colliders.contains(&h))
            .map(|o| format!("object '{}'", o.name))
            .unwrap_or_else(|| "an obstacle".into())
    }

    /// Whether the straight joint-space segment a -> b is collision-free.
    pub fn segment_free(&self, a: &JointVector, b: &JointVector, resolution: f64) -> bool {
        let n = (max_abs_diff(a, b) / resolution).ceil().max(1.0) as usize;
        (1..=n).all(|k| {
            self.collision_at(&lerp(a, b, k as f64 / n as f64))
                .is_none()
        })
    }
}
