//! The physical scene: a table, two Pandas side by side at one long edge, and
//! the task objects. Owns the Rapier world and advances it one fixed step at a
//! time, applying the motor targets and the grasp rules.
//!
//! World frame: origin on the table top, midway between the two arm bases;
//! x points from the robots across the table, y to the robots' left, z up.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::dynamics::SpringCoefficients;
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, ImpulseJointHandle, RigidBodyBuilder, RigidBodyHandle,
};

use crate::arm::{Arm, Side, FINGERS};
use crate::convert::{to_pose, to_vector};
use crate::error::Result;
use crate::kinematics::JointVector;

/// Physics step (s). 240 Hz keeps the 4500 Nm/rad motors and the 15 g fingers stable.
pub const DT: f64 = 1.0 / 240.0;
/// Distance between the two arm bases (m).
pub const ARM_SEPARATION: f64 = 0.65;
/// Table extent in the world frame: x and y ranges; its top is z = 0.
pub const TABLE_X: [f64; 2] = [-0.25, 1.05];
pub const TABLE_Y: [f64; 2] = [-0.8, 0.8];
pub const TABLE_THICKNESS: f64 = 0.05;
/// The region of the table both hands reach (x, y ranges), used to place objects.
pub const SHARED_WORKSPACE_X: [f64; 2] = [0.2, 0.6];
pub const SHARED_WORKSPACE_Y: [f64; 2] = [-0.3, 0.3];
/// Bounds accepted for TCP targets (world frame, m): the table plus headroom.
pub const WORKSPACE_MIN: [f64; 3] = [-0.25, -0.8, -0.02];
pub const WORKSPACE_MAX: [f64; 3] = [1.05, 0.8, 1.2];

/// Natural frequency (Hz) of the contact constraints: the step rate.
pub const CONTACT_FREQUENCY: f32 = 240.0;

/// Two colliders closer than this (m) touch, for the grasp rule.
pub const TOUCH_DISTANCE: f32 = 0.002;

/// World pose of an arm's base: on the table at x = 0, facing +x.
pub fn base_pose(side: Side) -> Isometry3<f64> {
    let y = match side {
        Side::Left => ARM_SEPARATION / 2.0,
        Side::Right => -ARM_SEPARATION / 2.0,
    };
    Isometry3::translation(0.0, y, 0.0)
}

/// A named rigid object of the scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    pub name: String,
    pub body: RigidBodyHandle,
    pub colliders: Vec<ColliderHandle>,
    /// Whether closing a gripper on it attaches it to the hand.
    pub graspable: bool,
    pub color: [f32; 3],
}

/// The fields of a [`Frame`] as `(name, NumPy dtype, shape)`, in this order: what
/// `Sim.take_frames()` returns (each with a leading time axis) and a dataset stores.
pub const FRAME_FIELDS: [(&str, &str, &[usize]); 8] = [
    ("time", "float64", &[]),
    ("joint_positions", "float64", &[2, 7]),
    ("joint_velocities", "float64", &[2, 7]),
    ("finger_positions", "float64", &[2, 2]),
    ("gripper_open", "bool", &[2]),
    ("tcp_pose", "float64", &[2, 7]),
    ("held_object", "int32", &[2]),
    ("keyframe_index", "int32", &[]),
];

/// The state of both arms at one control frame (left arm first).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub time: f64,
    /// Index of the keyframe action being executed (0-based; -1 before the first).
    pub keyframe_index: i32,
    pub joint_positions: [[f64; 7]; 2],
    pub joint_velocities: [[f64; 7]; 2],
    pub finger_positions: [[f64; 2]; 2],
    pub gripper_open: [bool; 2],
    pub tcp_pose: [[f64; 7]; 2],
    /// Segmentation id of the held object, -1 when the hand is empty.
    pub held_object: [i32; 2],
}

/// How a collider looks to the cameras: its segmentation id and colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Appearance {
    pub segment: u16,
    pub color: [f32; 3],
}

/// Segmentation ids: 0 is the background (no hit); the rest follow
/// `Scene::segment_names`.
pub const SEGMENT_TABLE: u16 = 1;
pub const SEGMENT_LEFT_ARM: u16 = 2;
pub const SEGMENT_RIGHT_ARM: u16 = 3;
/// The first task object's segmentation id; objects follow in insertion order.
pub const SEGMENT_FIRST_OBJECT: u16 = 4;
pub const TABLE_COLOR: [f32; 3] = [0.62, 0.48, 0.36];

/// Watches the recorded control frames, in the style of Rapier's `EventHandler`: the scene
/// calls it at every recorded frame, so what looks at an episode (the cameras of a
/// demonstration, `observation::FrameCapture`) runs there while the physics depends on
/// nothing of it.
pub trait FrameObserver: Send + Sync + std::any::Any {
    /// Frame `ordinal` (counted from 0 since the reset) has just been recorded.
    fn on_frame(&mut self, scene: &Scene, ordinal: usize);
    /// For the owner to get its observer back (`downcast_mut`).
    fn as_any_mut(&mut self) -> &mut dyn std::any::Any;
}

/// The simulated scene.
pub struct Scene {
    pub world: PhysicsWorld,
    pub arms: [Arm; 2],
    pub objects: Vec<SceneObject>,
    pub table: ColliderHandle,
    /// Segmentation id and colour of every collider, for the cameras.
    pub appearance: HashMap<ColliderHandle, Appearance>,
    /// Simulated time (s) and physics steps since reset.
    pub time: f64,
    pub steps: u64,
    /// Control-frame recording: every `record_every` physics steps (0 = off).
    pub record_every: usize,
    pub frames: Vec<Frame>,
    pub keyframe_index: i32,
    /// Frames recorded since reset (the ordinal of the next recorded frame).
    pub frames_recorded: usize,
    /// Called at every recorded frame (the camera capture of demonstrations); the
    /// physics does not know what it does.
    pub frame_observer: Option<Box<dyn FrameObserver>>,
    /// The episode's variation as the task drew it (colour, scale, placement), for people
    /// and datasets (`variation` attribute); set by the task's `build`.
    pub variation: String,
    /// What each hand held after the last step (attached or by friction).
    held: [Option<RigidBodyHandle>; 2],
    holds: [Option<Hold>; 2],
    max_slip: [f64; 2],
    /// Screw threads (the jar's lid), updated every step.
    pub threads: Vec<Thread>,
}

impl Scene {
    /// An empty table with both arms at `q_left` / `q_right`, grippers open.
    pub fn new(q_left: &JointVector, q_right: &JointVector) -> Result<Self> {
        let mut world = PhysicsWorld::new();
        world.gravity = to_vector(&Vector3::new(0.0, 0.0, -9.81));
        world.integration_parameters.dt = DT as f32;
        // Recycled contact manifolds keep their distances frozen between full
        // updates; fingers closing on an object then pass through it. Always
        // recompute contacts.
        world.integration_parameters.contact_recycling = false;
        // Stiff contacts: Rapier's default softness (30 Hz) lets a finger
        // squeezing with 70 N sink centimetres into what it holds (measured:
        // through a whole jar). At the step rate, with critical damping, a
        // 70 N squeeze sinks 0.3 mm into a 0.24 kg jar and 1 mm into a 15 g
        // cube (`tests/integration/physics.rs`). Four inner solver iterations: with two,
        // a squeezed jar standing on the table creeps into a tilt (3-13
        // degrees in 2 s, measured), with four it stays within 0.3 degrees.
        world.integration_parameters.contact_softness =
            SpringCoefficients::new(CONTACT_FREQUENCY, 1.0);
        world.integration_parameters.static_contact_softness =
            SpringCoefficients::new(2.0 * CONTACT_FREQUENCY, 1.0);
        world.integration_parameters.num_internal_pgs_iterations = 4;
        // Two substeps per step, not Rapier's default four. Every substep rebuilds both
        // arms' multibody mass matrices (60 % of a step, profiled), so this halves the
        // step; at 240 Hz, two keep every physics and task test within its tolerance and
        // the experts' success and slips unchanged (50 seeds). One substep does not: the
        // jar's lid slips its thread and the jar's grasps slip 9 mm instead of 4.
        world.integration_parameters.num_solver_iterations = 2;
        let half = Vector3::new(
            (TABLE_X[1] - TABLE_X[0]) / 2.0,
            (TABLE_Y[1] - TABLE_Y[0]) / 2.0,
            TABLE_THICKNESS / 2.0,
        );
        let centre = Vector3::new(
            (TABLE_X[0] + TABLE_X[1]) / 2.0,
            (TABLE_Y[0] + TABLE_Y[1]) / 2.0,
            -TABLE_THICKNESS / 2.0,
        );
        let table = ColliderBuilder::cuboid(half.x as f32, half.y as f32, half.z as f32)
            .translation(to_vector(&centre))
            .friction(0.8)
            .build();
        let table = world.colliders.insert(table);
        let left = Arm::spawn(&mut world, Side::Left, base_pose(Side::Left), q_left)?;
        let right = Arm::spawn(&mut world, Side::Right, base_pose(Side::Right), q_right)?;
        let mut appearance = HashMap::new();
        appearance.insert(
            table,
            Appearance {
                segment: SEGMENT_TABLE,
                color: TABLE_COLOR,
            },
        );
        for (arm, segment) in [(&left, SEGMENT_LEFT_ARM), (&right, SEGMENT_RIGHT_ARM)] {
            for c in &arm.colliders {
                appearance.insert(
                    c.handle,
                    Appearance {
                        segment,
                        color: arm.kin.model.link_colors[c.link],
                    },
                );
            }
        }
        Ok(Self {
            world,
            arms: [left, right],
            objects: Vec::new(),
            table,
            appearance,
            time: 0.0,
            steps: 0,
            record_every: 0,
            frames: Vec::new(),
            keyframe_index: -1,
            frames_recorded: 0,
            frame_observer: None,
            variation: String::new(),
            held: [None; 2],
            holds: [None, None],
            max_slip: [0.0; 2],
            threads: Vec::new(),
        })
    }

    /// Name of every segmentation id, indexed by id.
    pub fn segment_names(&self) -> Vec<String> {
        let mut names: Vec<String> = ["background", "table", "left_arm", "right_arm"]
            .map(String::from)
            .to_vec();
        names.extend(self.objects.iter().map(|o| o.name.clone()));
        names
    }

    /// Registers a task object made of bodies/colliders the caller created
    /// (articulated objects, compound shapes), so that grasping, cameras and
    /// collision descriptions know it. Returns its index in `objects`.
    pub fn register_object(
        &mut self,
        name: &str,
        body: RigidBodyHandle,
        colliders: Vec<ColliderHandle>,
        color: [f32; 3],
        graspable: bool,
    ) -> usize {
        let segment = SEGMENT_FIRST_OBJECT + self.objects.len() as u16;
        for &c in &colliders {
            self.appearance.insert(c, Appearance { segment, color });
        }
        self.objects.push(SceneObject {
            name: name.to_string(),
            body,
            colliders,
            graspable,
            color,
        });
        self.objects.len() - 1
    }

    /// Gives one collider of an object its own colour (a handle on a drawer).
    pub fn set_color(&mut self, collider: ColliderHandle, color: [f32; 3]) {
        if let Some(a) = self.appearance.get_mut(&collider) {
            a.color = color;
        }
    }

    pub fn arm(&self, side: Side) -> &Arm {
        &self.arms[side.index()]
    }

    pub fn arm_mut(&mut self, side: Side) -> &mut Arm {
        &mut self.arms[side.index()]
    }

    /// Adds a dynamic box (half extents in m, density in kg/m^3).
    pub fn add_box(
        &mut self,
        name: &str,
        half_extents: [f64; 3],
        pose: &Isometry3<f64>,
        density: f64,
        color: [f32; 3],
        graspable: bool,
    ) -> usize {
        let body = RigidBodyBuilder::dynamic()
            .pose(to_pose(pose))
            .can_sleep(false)
            .build();
        let body = self.world.bodies.insert(body);
        let [x, y, z] = half_extents;
        let collider = ColliderBuilder::cuboid(x as f32, y as f32, z as f32)
            .density(density as f32)
            .friction(1.0)
            .build();
        let c = self
            .world
            .colliders
            .insert_with_parent(collider, body, &mut self.world.bodies);
        self.register_object(name, body, vec![c], color, graspable)
    }

    pub fn object_by_name(&self, name: &str) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.name == name)
    }

    pub fn object_of_body(&self, body: RigidBodyHandle) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.body == body)
    }

    /// Name of the object the hand of `side` holds, if any: the one its grasp
    /// attached, or the one a closed gripper squeezes between both fingers
    /// (held by friction), as of the last physics step.
    pub fn held_object(&self, side: Side) -> Option<&str> {
        let body = self.held[side.index()]?;
        self.object_of_body(body).map(|o| o.name.as_str())
    }

    /// Body of the object the hand of `side` holds (see `held_object`).
    pub fn held_body(&self, side: Side) -> Option<RigidBodyHandle> {
        self.held[side.index()]
    }

    /// Worst slip (m) of any object held by the hand of `side` since reset:
    /// how far the point between the fingertips moved over the object's
    /// surface while the hold lasted.
    pub fn max_slip(&self, side: Side) -> f64 {
        self.max_slip[side.index()]
    }

    /// Mass (kg) the hand of `side` carries: a held object's weight, shared
    /// by the hands holding it, only while nothing else supports it (no
    /// contact with anything but the arms, no joint but grasps). A jar on the
    /// table, a lid on its thread or a cabinet under a hand weigh nothing here.
    pub fn payload(&self, side: Side) -> f64 {
        let Some(body) = self.held[side.index()] else {
            return 0.0;
        };
        if !self.carried(body) {
            return 0.0;
        }
        let hands = self
            .held
            .iter()
            .filter(|h| **h == Some(body))
            .count()
            .max(1);
        self.world.bodies[body].mass() as f64 / hands as f64
    }

    /// Whether `body` hangs from the hands alone: nothing supports it.
    fn carried(&self, body: RigidBodyHandle) -> bool {
        !self.supported(body, &mut Vec::new())
    }

    /// Whether the table bears (some of) `body`'s weight: it touches the
    /// table, rests on an object that is supported, or is jointed (not by a
    /// grasp) to one. `visited` cuts cycles (a jar and the lid on it).
    fn supported(&self, body: RigidBodyHandle, visited: &mut Vec<RigidBodyHandle>) -> bool {
        if visited.contains(&body) {
            return false;
        }
        visited.push(body);
        let grasps: Vec<ImpulseJointHandle> = self
            .arms
            .iter()
            .filter_map(|a| a.grasp.as_ref().map(|g| g.joint))
            .collect();
        let jointed: Vec<RigidBodyHandle> = self
            .world
            .impulse_joints
            .attached_joints(body)
            .filter(|(_, _, j, _)| !grasps.contains(j))
            .map(|(b1, b2, _, _)| if b1 == body { b2 } else { b1 })
            .collect();
        if jointed
            .into_iter()
            .any(|other| self.supported(other, visited))
        {
            return true;
        }
        let Some(object) = self.object_of_body(body) else {
            return false;
        };
        let mut below = Vec::new();
        for &c in &object.colliders {
            for p in self.world.narrow_phase.contact_pairs_with(c) {
                let touch = p
                    .manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|pt| pt.dist < TOUCH_DISTANCE));
                if !touch {
                    continue;
                }
                let (other, sign) = if p.collider1 == c {
                    (p.collider2, -1.0)
                } else {
                    (p.collider1, 1.0)
                };
                if other == self.table {
                    return true;
                }
                // The other body lies below when the normal from it to this one points up.
                let up = p.manifolds().iter().any(|m| sign * m.data.normal.z > 0.5);
                if let Some(b) = self.world.colliders[other].parent() {
                    if up && self.object_of_body(b).is_some() {
                        below.push(b);
                    }
                }
            }
        }
        below.into_iter().any(|b| self.supported(b, visited))
    }

    /// The colliders that touch `collider` (closer than `TOUCH_DISTANCE`).
    fn touching(&self, collider: ColliderHandle) -> impl Iterator<Item = ColliderHandle> + '_ {
        self.world
            .narrow_phase
            .contact_pairs_with(collider)
            .filter_map(move |p| {
                // Rapier keeps speculative contacts up to 2 cm apart: count real touches only.
                let touch = p
                    .manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|c| c.dist < TOUCH_DISTANCE));
                touch.then(|| {
                    if p.collider1 == collider {
                        p.collider2
                    } else {
                        p.collider1
                    }
                })
            })
    }

    /// Bodies of the scene objects that touch the finger `finger` (0 or 1) of `side`.
    fn objects_touching_finger(&self, side: Side, finger: usize) -> Vec<RigidBodyHandle> {
        let link = FINGERS[finger];
        let mut bodies: Vec<RigidBodyHandle> = self
            .arm(side)
            .colliders
            .iter()
            .filter(|c| c.link == link)
            .flat_map(|c| self.touching(c.handle))
            .filter_map(|c| self.world.colliders[c].parent())
            .filter(|b| self.object_of_body(*b).is_some())
            .collect();
        bodies.sort_by_key(|b| b.0);
        bodies.dedup();
        bodies
    }

    /// The objects that touch both fingers of `side`, in scene order.
    pub fn objects_between_fingers(&self, side: Side) -> Vec<RigidBodyHandle> {
        let (a, b) = (
            self.objects_touching_finger(side, 0),
            self.objects_touching_finger(side, 1),
        );
        self.objects
            .iter()
            .map(|o| o.body)
            .filter(|o| a.contains(o) && b.contains(o))
            .collect()
    }

    /// The graspable object that touches both fingers of `side`, if any.
    pub fn object_between_fingers(&self, side: Side) -> Option<RigidBodyHandle> {
        self.objects_between_fingers(side)
            .into_iter()
            .find(|&b| self.object_of_body(b).is_some_and(|o| o.graspable))
    }

    /// Whether any collider of `side`'s arm touches a collider of `body`.
    pub fn arm_touches(&self, side: Side, body: RigidBodyHandle) -> bool {
        self.arm(side).colliders.iter().any(|c| {
            self.touching(c.handle)
                .any(|o| self.world.colliders[o].parent() == Some(body))
        })
    }

    /// Total contact force (N) between the arm of `side` and `body` over the
    /// last step.
    pub fn contact_force(&self, side: Side, body: RigidBodyHandle) -> f64 {
        let mut impulse = 0.0;
        for c in &self.arm(side).colliders {
            for p in self.world.narrow_phase.contact_pairs_with(c.handle) {
                let other = if p.collider1 == c.handle {
                    p.collider2
                } else {
                    p.collider1
                };
                if self.world.colliders[other].parent() == Some(body) {
                    impulse += p.total_impulse_magnitude() as f64;
                }
            }
        }
        impulse / DT
    }

    /// Whether any finger of `side` touches a collider of `body`.
    pub fn finger_touches(&self, side: Side, body: RigidBodyHandle) -> bool {
        (0..2).any(|f| self.objects_touching_finger(side, f).contains(&body))
    }

    /// Advances the world by one physics step.
    pub fn step(&mut self) {
        for side in Side::BOTH {
            let payload = self.payload(side);
            let arm = &self.arms[side.index()];
            arm.apply_motor_targets(&mut self.world, payload);
        }
        self.world.step();
        self.time += DT;
        self.steps += 1;
        self.update_threads();
        self.update_grasps();
        if self.record_every > 0 && self.steps.is_multiple_of(self.record_every as u64) {
            let frame = self.frame();
            self.frames.push(frame);
            let ordinal = self.frames_recorded;
            self.frames_recorded += 1;
            if let Some(mut observer) = self.frame_observer.take() {
                observer.on_frame(self, ordinal);
                self.frame_observer = Some(observer);
            }
        }
    }

    /// The current control frame.
    pub fn frame(&self) -> Frame {
        let w = &self.world;
        let held = |s: Side| {
            self.held[s.index()]
                .and_then(|b| self.objects.iter().position(|o| o.body == b))
                .map(|i| (SEGMENT_FIRST_OBJECT as usize + i) as i32)
                .unwrap_or(-1)
        };
        Frame {
            time: self.time,
            keyframe_index: self.keyframe_index,
            joint_positions: Side::BOTH.map(|s| self.arm(s).q(w)),
            joint_velocities: Side::BOTH.map(|s| self.arm(s).qd(w)),
            finger_positions: Side::BOTH.map(|s| self.arm(s).fingers(w)),
            gripper_open: Side::BOTH.map(|s| self.arm(s).gripper_open),
            tcp_pose: Side::BOTH.map(|s| crate::convert::pose7(&self.arm(s).tcp_world(w))),
            held_object: Side::BOTH.map(held),
        }
    }

    /// RLBench's grasp rule: a closing gripper whose fingers both touch a
    /// graspable object attaches it; an opening gripper releases it. Then the
    /// holds of this step (attached, or squeezed between both closed fingers)
    /// and how far each held object slipped in its hand.
    fn update_grasps(&mut self) {
        for side in Side::BOTH {
            let arm = &self.arms[side.index()];
            if arm.gripper_open {
                if arm.grasp.is_some() {
                    self.arms[side.index()].release(&mut self.world);
                }
            } else if arm.grasp.is_none() {
                // An object the other hand holds may be held by both (hand-over).
                if let Some(body) = self.object_between_fingers(side) {
                    let arm = &mut self.arms[side.index()];
                    arm.attach(&mut self.world, body);
                    // Hold the fingers where they met the object instead of crushing it.
                    let f = arm.fingers(&self.world);
                    arm.finger_target = (f[0] + f[1]) / 2.0;
                }
            }
        }
        for side in Side::BOTH {
            let i = side.index();
            let arm = &self.arms[i];
            let held = arm.holds().or_else(|| {
                if arm.gripper_open {
                    None
                } else {
                    self.objects_between_fingers(side).first().copied()
                }
            });
            self.held[i] = held;
            let Some(body) = held else {
                self.holds[i] = None;
                continue;
            };
            let tcp = Point3::from(arm.tcp_world(&self.world).translation.vector);
            let on_object = crate::convert::from_pose(self.world.bodies[body].position())
                .inverse_transform_point(&tcp);
            match &mut self.holds[i] {
                Some(h) if h.body == body => {
                    h.slip = h.slip.max((on_object - h.point).norm());
                    self.max_slip[i] = self.max_slip[i].max(h.slip);
                }
                _ => {
                    self.holds[i] = Some(Hold {
                        body,
                        point: on_object,
                        slip: 0.0,
                    })
                }
            }
        }
    }

    /// Adds a thread between `parent` and `child` (see `Thread`); returns its index.
    pub fn add_thread(&mut self, thread: Thread) -> usize {
        self.threads.push(thread);
        self.threads.len() - 1
    }

    /// Measures every thread's turn and lets go of those turned far enough,
    /// after each physics step (so that a lid comes free the moment it has
    /// been unscrewed, not at the end of a keyframe).
    fn update_threads(&mut self) {
        for t in &mut self.threads {
            if t.released {
                continue;
            }
            let parent = crate::convert::from_pose(self.world.bodies[t.parent].position());
            let child = crate::convert::from_pose(self.world.bodies[t.child].position());
            let rel = parent.inverse() * child;
            // The relative yaw, unwrapped step by step (it changes by far less
            // than half a turn per step).
            let yaw = crate::convert::yaw_of(&rel.rotation);
            let delta = (yaw - t.last_yaw + std::f64::consts::PI)
                .rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            t.last_yaw = yaw;
            t.angle += delta;
            if (rel.translation.vector - t.seat).norm() > THREAD_SEATED_TOLERANCE {
                continue;
            }
            // Clockwise turns tighten the thread (down to its seat, no
            // further); the anti-clockwise turn since the tightest point
            // unscrews it.
            t.tightest = t.tightest.min(t.angle);
            t.turned = t.turned.max(t.angle - t.tightest);
            if t.turned >= t.release_angle {
                t.released = true;
                if let Some(j) = t.joint.take() {
                    self.world.impulse_joints.remove(j, true);
                }
            }
        }
    }
}

/// A child body screwed onto a parent (a lid on a jar). The thread measures
/// how far the child has been turned anti-clockwise about the parent's z axis
/// while it sits on its seat, and counts as released once that passes
/// `release_angle`; an optional joint (a revolute joint with friction that
/// holds the child on the seat) is removed at that moment.
#[derive(Debug, Clone)]
pub struct Thread {
    pub parent: RigidBodyHandle,
    pub child: RigidBodyHandle,
    /// The child's position in the parent frame when seated.
    pub seat: Vector3<f64>,
    pub joint: Option<ImpulseJointHandle>,
    pub release_angle: f64,
    /// Largest anti-clockwise turn measured while seated (rad), from the
    /// tightest (most clockwise) angle reached before it.
    pub turned: f64,
    pub released: bool,
    /// The child's yaw on the parent, unwrapped (rad; 0 as built), its last
    /// wrapped value, and its most clockwise value while seated.
    pub angle: f64,
    pub last_yaw: f64,
    pub tightest: f64,
}

impl Thread {
    /// A thread with the child seated at yaw 0, not turned yet.
    pub fn new(
        parent: RigidBodyHandle,
        child: RigidBodyHandle,
        seat: Vector3<f64>,
        joint: Option<ImpulseJointHandle>,
        release_angle: f64,
    ) -> Self {
        Self {
            parent,
            child,
            seat,
            joint,
            release_angle,
            turned: 0.0,
            released: false,
            angle: 0.0,
            last_yaw: 0.0,
            tightest: 0.0,
        }
    }
}

/// A child farther than this (m) from its seat is off the thread: turning it
/// there does not unscrew it.
pub const THREAD_SEATED_TOLERANCE: f64 = 0.005;

/// What a hand holds and where: the point between the fingertips (the TCP)
/// in the object's frame when the hold began, and the farthest it has moved
/// from there since (m).
#[derive(Debug, Clone)]
pub struct Hold {
    pub body: RigidBodyHandle,
    pub point: Point3<f64>,
    pub slip: f64,
}
