//! Helpers the four tasks share: the variation palette, placement by rejection
//! sampling, compound bodies, grasp orientations, and the bookkeeping that turns
//! one-arm expert waypoints into bimanual keyframe actions.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder, RigidBodyHandle};

use crate::action::{ArmAction, KeyframeAction};
use crate::arm::{top_down, Side};
use crate::convert::to_pose;
use crate::error::{Result, SimError};
use crate::motion::{self, CollisionChecker, MotionConfig, Route};
use crate::scene::{base_pose, Scene};

/// RLBench's 20 variation colours (`rlbench/const.py`), name and RGB.
pub const COLORS: [(&str, [f32; 3]); 20] = [
    ("red", [1.0, 0.0, 0.0]),
    ("maroon", [0.5, 0.0, 0.0]),
    ("lime", [0.0, 1.0, 0.0]),
    ("green", [0.0, 0.5, 0.0]),
    ("blue", [0.0, 0.0, 1.0]),
    ("navy", [0.0, 0.0, 0.5]),
    ("yellow", [1.0, 1.0, 0.0]),
    ("cyan", [0.0, 1.0, 1.0]),
    ("magenta", [1.0, 0.0, 1.0]),
    ("silver", [0.75, 0.75, 0.75]),
    ("gray", [0.5, 0.5, 0.5]),
    ("orange", [1.0, 0.5, 0.0]),
    ("olive", [0.5, 0.5, 0.0]),
    ("purple", [0.5, 0.0, 0.5]),
    ("teal", [0.0, 0.5, 0.5]),
    ("azure", [0.0, 0.5, 1.0]),
    ("violet", [0.5, 0.0, 1.0]),
    ("rose", [1.0, 0.0, 0.5]),
    ("black", [0.0, 0.0, 0.0]),
    ("white", [1.0, 1.0, 1.0]),
];

/// The reference's object scale variation: uniform(0.9, 1.01).
pub const SCALE_RANGE: [f64; 2] = [0.9, 1.01];

/// Draws one of the 20 colours: (name, RGB).
pub fn sample_color(rng: &mut ChaCha8Rng) -> (&'static str, [f32; 3]) {
    COLORS[rng.random_range(0..COLORS.len())]
}

pub fn sample_scale(rng: &mut ChaCha8Rng) -> f64 {
    rng.random_range(SCALE_RANGE[0]..SCALE_RANGE[1])
}

/// Rejection attempts before placement gives up. The accepted regions used
/// here cover at least a tenth of their sampling boxes, so 200 failures in a
/// row (odds below 1e-9) do not happen; the bound only keeps the loop finite.
const PLACEMENT_ATTEMPTS: usize = 200;

/// Samples a table position (x, y) in the box `x` x `y` that is nearer the base
/// of `near` than the other arm's base, by at least `margin` (m), and that
/// satisfies `accept` (task-specific clearance). Rejection sampling, as the
/// reference does, so that the distribution is uniform over the accepted region.
pub fn sample_position(
    rng: &mut ChaCha8Rng,
    near: Side,
    x: [f64; 2],
    y: [f64; 2],
    margin: f64,
    accept: impl Fn(f64, f64) -> bool,
) -> Result<[f64; 2]> {
    let (b_near, b_far) = (
        base_pose(near).translation.vector,
        base_pose(near.other()).translation.vector,
    );
    for _ in 0..PLACEMENT_ATTEMPTS {
        let p = Vector3::new(
            rng.random_range(x[0]..x[1]),
            rng.random_range(y[0]..y[1]),
            0.0,
        );
        if (p - b_near).norm() + margin < (p - b_far).norm() && accept(p.x, p.y) {
            return Ok([p.x, p.y]);
        }
    }
    Err(SimError::InvalidArgument(format!(
        "no object placement nearer the {} arm found in x {x:?}, y {y:?} after {PLACEMENT_ATTEMPTS} draws",
        near.name()
    )))
}

/// The reference's start-state noise of one arm: a single value `n` drawn
/// from U(-xy, xy) and applied to both x and y (a diagonal offset), and a
/// height offset from U(z[0], z[1]); the arm's first keyframe moves its TCP
/// from the home pose by (n, n, dz).
pub fn sample_noise(rng: &mut ChaCha8Rng, xy: f64, z: [f64; 2]) -> Vector3<f64> {
    let n = if xy > 0.0 {
        rng.random_range(-xy..xy)
    } else {
        0.0
    };
    let dz = if z[1] > z[0] {
        rng.random_range(z[0]..z[1])
    } else {
        z[0]
    };
    Vector3::new(n, n, dz)
}

/// Start-state noise of the reference's open_jar demos: xy +-5 cm, z -3..+1 cm.
pub const JAR_NOISE_XY: f64 = 0.05;
pub const JAR_NOISE_Z: [f64; 2] = [-0.03, 0.01];
/// Start-state noise of the reference's drawer demos: xy +-2 cm, z +-1.75 cm.
pub const DRAWER_NOISE_XY: f64 = 0.02;
pub const DRAWER_NOISE_Z: [f64; 2] = [-0.0175, 0.0175];

/// The start-state noise keyframe of `side`: its home TCP pose moved by `noise`.
pub fn noise_waypoint(scene: &Scene, side: Side, noise: Vector3<f64>) -> Waypoint {
    let arm = scene.arm(side);
    let home = arm.base * arm.kin.fk(&crate::robot::HOME_Q);
    Waypoint::free(side, shifted(&home, noise), scene.arm(side).gripper_open)
}

/// Phases 0 and 1 of every noisy expert: the stabilizing arm's noise move,
/// then the acting arm's (the reference runs both before anything else).
/// `None` for later phases.
pub fn noise_phase(
    k: usize,
    scene: &Scene,
    acting: Side,
    noise: &[Vector3<f64>; 2],
) -> Option<Vec<Vec<Waypoint>>> {
    let side = match k {
        0 => acting.other(),
        1 => acting,
        _ => return None,
    };
    Some(vec![vec![noise_waypoint(scene, side, noise[side.index()])]])
}

/// One primitive of a compound body, in the body frame.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    Cuboid {
        half: [f64; 3],
    },
    /// A cylinder whose axis is the body frame's z axis (Rapier's are along y).
    Cylinder {
        radius: f64,
        half_height: f64,
    },
    /// A cylinder along the body frame's y axis (a horizontal bar).
    CylinderY {
        radius: f64,
        half_height: f64,
    },
    /// A regular prism about the body frame's z axis: `sides` flat faces at
    /// distance `apothem` from the axis, the first face's normal at angle
    /// pi / sides from x. Flat faces give a finger pad a face contact (four
    /// points) where a cylinder gives it a line that the solver lets roll.
    Prism {
        apothem: f64,
        half_height: f64,
        sides: usize,
    },
}

#[derive(Debug, Clone, Copy)]
pub struct Part {
    pub shape: Shape,
    pub centre: [f64; 3],
    /// Rotation of the part about the body's z axis (rad).
    pub yaw: f64,
}

impl Part {
    pub fn cuboid(centre: [f64; 3], half: [f64; 3]) -> Self {
        Self {
            shape: Shape::Cuboid { half },
            centre,
            yaw: 0.0,
        }
    }

    /// A box given by its min and max corners (body frame), the natural way
    /// to write furniture panels.
    pub fn slab(min: [f64; 3], max: [f64; 3]) -> Self {
        Self::cuboid(
            std::array::from_fn(|i| (min[i] + max[i]) / 2.0),
            std::array::from_fn(|i| (max[i] - min[i]) / 2.0),
        )
    }

    pub fn cylinder(centre: [f64; 3], radius: f64, half_height: f64) -> Self {
        Self {
            shape: Shape::Cylinder {
                radius,
                half_height,
            },
            centre,
            yaw: 0.0,
        }
    }

    /// Volume (m^3), to give a body a chosen mass.
    pub fn volume(&self) -> f64 {
        match self.shape {
            Shape::Cuboid { half } => 8.0 * half[0] * half[1] * half[2],
            Shape::Cylinder {
                radius,
                half_height,
            }
            | Shape::CylinderY {
                radius,
                half_height,
            } => std::f64::consts::PI * radius * radius * 2.0 * half_height,
            Shape::Prism {
                apothem,
                half_height,
                sides,
            } => {
                let n = sides as f64;
                n * apothem * apothem * (std::f64::consts::PI / n).tan() * 2.0 * half_height
            }
        }
    }

    /// A regular prism about the body's z axis (see `Shape::Prism`).
    pub fn prism(centre: [f64; 3], apothem: f64, half_height: f64, sides: usize) -> Self {
        Self {
            shape: Shape::Prism {
                apothem,
                half_height,
                sides,
            },
            centre,
            yaw: 0.0,
        }
    }

    /// The same part turned by `yaw` about the body's z axis (its centre stays).
    pub fn yawed(self, yaw: f64) -> Self {
        Self { yaw, ..self }
    }

    /// A bar along the body frame's y axis.
    pub fn bar_y(centre: [f64; 3], radius: f64, half_length: f64) -> Self {
        Self {
            shape: Shape::CylinderY {
                radius,
                half_height: half_length,
            },
            centre,
            yaw: 0.0,
        }
    }
}

/// What a compound body is made of.
#[derive(Debug, Clone, Copy)]
pub struct Material {
    /// kg/m^3, applied to every part.
    pub density: f64,
    pub friction: f64,
}

/// A prism's collider: the convex hull of its corners. A hull cannot fail
/// for a prism of positive size and at least three sides; should it, the
/// circumscribed cylinder stands in.
fn prism_collider(
    apothem: f64,
    half_height: f64,
    sides: usize,
) -> (ColliderBuilder, UnitQuaternion<f64>) {
    let n = sides.max(3);
    let r = apothem / (std::f64::consts::PI / n as f64).cos();
    let corners: Vec<rapier3d::math::Vector> = (0..n)
        .flat_map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            [-half_height, half_height].map(|z| {
                rapier3d::math::Vector::new((r * a.cos()) as f32, (r * a.sin()) as f32, z as f32)
            })
        })
        .collect();
    match ColliderBuilder::convex_hull(&corners) {
        Some(hull) => (hull, UnitQuaternion::identity()),
        None => (
            ColliderBuilder::cylinder(half_height as f32, r as f32),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        ),
    }
}

impl Scene {
    /// Adds a dynamic body made of `parts` at `pose`, registers it as the
    /// object `name` and returns its body handle.
    pub fn add_compound(
        &mut self,
        name: &str,
        pose: &Isometry3<f64>,
        parts: &[Part],
        material: Material,
        color: [f32; 3],
        graspable: bool,
    ) -> RigidBodyHandle {
        let body = RigidBodyBuilder::dynamic()
            .pose(to_pose(pose))
            .can_sleep(false)
            .build();
        let body = self.world.bodies.insert(body);
        let colliders = parts
            .iter()
            .map(|part| {
                let [x, y, z] = part.centre;
                let (builder, rotation) = match part.shape {
                    Shape::Cuboid { half: [hx, hy, hz] } => (
                        ColliderBuilder::cuboid(hx as f32, hy as f32, hz as f32),
                        UnitQuaternion::identity(),
                    ),
                    Shape::Cylinder {
                        radius,
                        half_height,
                    } => (
                        ColliderBuilder::cylinder(half_height as f32, radius as f32),
                        UnitQuaternion::from_axis_angle(
                            &Vector3::x_axis(),
                            std::f64::consts::FRAC_PI_2,
                        ),
                    ),
                    Shape::CylinderY {
                        radius,
                        half_height,
                    } => (
                        ColliderBuilder::cylinder(half_height as f32, radius as f32),
                        UnitQuaternion::identity(),
                    ),
                    Shape::Prism {
                        apothem,
                        half_height,
                        sides,
                    } => prism_collider(apothem, half_height, sides),
                };
                let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), part.yaw);
                let local = Isometry3::from_parts(Translation3::new(x, y, z), yaw * rotation);
                let collider = builder
                    .position(to_pose(&local))
                    .density(material.density as f32)
                    .friction(material.friction as f32)
                    .build();
                self.world
                    .colliders
                    .insert_with_parent(collider, body, &mut self.world.bodies)
            })
            .collect();
        self.register_object(name, body, colliders, color, graspable);
        body
    }

    /// World pose of a rigid body.
    pub fn body_pose(&self, body: RigidBodyHandle) -> Isometry3<f64> {
        crate::convert::from_pose(self.world.bodies[body].position())
    }
}

/// A hand orientation pointing horizontally along `approach_yaw` (world yaw of
/// the hand's z axis), fingers closing horizontally; `knuckle_up` picks which
/// way the hand's x axis points (up or down), the two mirror-image wrists.
pub fn horizontal_pinch(approach_yaw: f64, knuckle_up: bool) -> UnitQuaternion<f64> {
    let z = Vector3::new(approach_yaw.cos(), approach_yaw.sin(), 0.0);
    let x = Vector3::new(0.0, 0.0, if knuckle_up { 1.0 } else { -1.0 });
    let y = z.cross(&x);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

/// A hand orientation pointing horizontally along `approach_yaw`, fingers
/// closing vertically (the gripper's y axis up when `y_up`, down otherwise):
/// what pinches a horizontal bar from above and below.
pub fn vertical_pinch(approach_yaw: f64, y_up: bool) -> UnitQuaternion<f64> {
    let z = Vector3::new(approach_yaw.cos(), approach_yaw.sin(), 0.0);
    let y = Vector3::new(0.0, 0.0, if y_up { 1.0 } else { -1.0 });
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

/// A hand pointing down but tilted by `pitch` (rad) about its finger axis,
/// fingers closing perpendicular to world yaw `yaw` as `top_down(yaw)`: the
/// hand's z leans towards `lean` (a horizontal direction, projected onto the
/// plane the tilt allows), which brings the wrist back from a far target.
pub fn pitched_down(yaw: f64, pitch: f64, lean: Vector3<f64>) -> UnitQuaternion<f64> {
    let y = Vector3::new(yaw.sin(), -yaw.cos(), 0.0);
    let across = Vector3::new(-yaw.cos(), -yaw.sin(), 0.0);
    let u = if across.dot(&lean) >= 0.0 {
        across
    } else {
        -across
    };
    let z = -Vector3::z() * pitch.cos() + u * pitch.sin();
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

pub fn at(p: Vector3<f64>, rotation: UnitQuaternion<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p), rotation)
}

/// Top-down hand at `p`, fingers closing perpendicular to world yaw `yaw`.
pub fn top_down_at(p: Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    at(p, top_down(yaw))
}

/// Where the motion layer would put `side`'s joints for each waypoint of
/// `plan`, in turn, by `motion::route`, the decision `motion::move_to` itself
/// makes (no copy of it here): the straight TCP line when IK follows it (and,
/// for a collision-checked move, it is free), else the goal move_to plans to,
/// which must then be collision-free (a `line_only` waypoint takes no plan). A move that ignores collisions must not reach anything
/// but the objects it `touches`. Returns the summed joint motion, `None` when
/// a waypoint is unreachable or would collide. Collisions are checked
/// against the scene as it is now (objects do not move while an expert plans
/// one arm's phase). A plan that passes reaches every waypoint on the branch
/// predicted here.
pub fn plan_cost(scene: &Scene, plan: &[Waypoint]) -> Option<f64> {
    let Some(side) = plan.first().map(|w| w.side) else {
        return Some(0.0);
    };
    let arm = scene.arm(side);
    let plan: Vec<Waypoint> = plan
        .iter()
        .map(|w| Waypoint {
            pose: canonical(&w.pose),
            ..w.clone()
        })
        .collect();
    let motion = MotionConfig::default();
    let checker = CollisionChecker::new(scene, side, &motion);
    let resolution = motion.check_resolution;
    let mut q = arm.q(&scene.world);
    let mut cost = 0.0;
    for wp in &plan {
        // move_to's own decision: the line, or a plan to the goal it would choose.
        let route = motion::route(
            &arm.kin,
            &arm.base,
            &checker,
            &q,
            &wp.pose,
            wp.ignore_collisions,
            &motion,
        )
        .ok()?;
        let path = match route {
            Route::Line(line) => line,
            Route::PlanTo(_) if wp.line_only => return None,
            Route::PlanTo(goal) => {
                if !wp.ignore_collisions && checker.collision_at(&goal).is_some() {
                    return None;
                }
                vec![q, goal]
            }
        };
        if wp.ignore_collisions {
            // Such a move may touch what it grasps (and what it holds), nothing else.
            let contact = CollisionChecker::allowing(scene, side, wp.touches);
            if path
                .windows(2)
                .any(|w| !contact.segment_free(&w[0], &w[1], resolution))
            {
                return None;
            }
        }
        let next = *path
            .last()
            .expect("paths start at the current configuration");
        cost += next
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        q = next;
    }
    Some(cost)
}

/// Height (m) of the alternative lead-in: a waypoint this much above the
/// pre-grasp, for when the direct move lands the arm on an awkward IK branch.
pub const LEAD_IN_RAISE: f64 = 0.15;

/// Candidate plans for a grasp approach: the pre-grasp `pre` then `rest`; or
/// the same after a lead-in `LEAD_IN_RAISE` above `pre`.
pub fn approaches(side: Side, pre: &Isometry3<f64>, rest: Vec<Waypoint>) -> Vec<Vec<Waypoint>> {
    let direct: Vec<Waypoint> = std::iter::once(Waypoint::free(side, *pre, true))
        .chain(rest.iter().cloned())
        .collect();
    let mut raised = vec![Waypoint::free(
        side,
        shifted(pre, Vector3::z() * LEAD_IN_RAISE),
        true,
    )];
    raised.extend(direct.iter().cloned());
    vec![direct, raised]
}

/// The candidate plan its arm executes with the least joint motion; the first
/// one when none is feasible (its failing move then reports why, as any
/// unreachable keyframe does). Candidates differ in choices that are
/// equivalent for the object: mirror-image wrists, symmetric grasp yaws.
pub fn cheapest(scene: &Scene, candidates: Vec<Vec<Waypoint>>) -> Vec<Waypoint> {
    if candidates.len() == 1 {
        return candidates.into_iter().next().unwrap_or_default();
    }
    let best = cheapest_feasible(scene, &candidates).unwrap_or(0);
    candidates.into_iter().nth(best).unwrap_or_default()
}

/// The index of the cheapest candidate its arm can execute (the first of
/// equally cheap ones), or None when none is feasible.
pub fn cheapest_feasible(scene: &Scene, candidates: &[Vec<Waypoint>]) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .filter_map(|(i, c)| plan_cost(scene, c).map(|cost| (cost, i)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, i)| i)
}

/// The first candidate plan its arm can execute, for candidates listed in
/// the expert's order of preference; the first one when none is feasible
/// (its failing move then reports why). Unlike `cheapest`, the choice does
/// not hinge on which of several equivalent plans moves the joints least
/// from wherever the start noise left them, so demos of similar scenes share
/// one label: a behaviour-cloning policy otherwise learns the mix of them,
/// whose argmax can be none of the plans.
pub fn first_feasible(scene: &Scene, candidates: Vec<Vec<Waypoint>>) -> Vec<Waypoint> {
    let best = candidates
        .iter()
        .position(|c| plan_cost(scene, c).is_some())
        .unwrap_or(0);
    candidates.into_iter().nth(best).unwrap_or_default()
}

/// A scripted expert: phases of one arm's waypoints, each phase planned from
/// the scene when it starts (the stabilizing arm's phases first, then the
/// acting arm's, as VoxAct-B's demos).
#[derive(Debug, Default)]
pub struct Script {
    phases: Vec<Vec<Waypoint>>,
}

impl Script {
    /// The bimanual action of keyframe `step`. When the planned phases are
    /// used up, `next_phase(index, scene)` gives the candidate plans of the
    /// next phase (`None`: the script is over).
    pub fn action(
        &mut self,
        scene: &Scene,
        step: usize,
        mut next_phase: impl FnMut(usize, &Scene) -> Option<Vec<Vec<Waypoint>>>,
    ) -> Option<KeyframeAction> {
        loop {
            if let Some(wp) = self.phases.iter().flatten().nth(step) {
                return Some(wp.action(scene));
            }
            let candidates = next_phase(self.phases.len(), scene)?;
            let phase = cheapest(scene, candidates);
            if phase.is_empty() {
                return None;
            }
            self.phases.push(phase);
        }
    }
}

/// One expert waypoint: a target for one arm while the other holds still.
#[derive(Debug, Clone)]
pub struct Waypoint {
    pub side: Side,
    pub pose: Isometry3<f64>,
    pub gripper_open: bool,
    pub ignore_collisions: bool,
    /// The objects a move that ignores collisions is meant to touch; the
    /// expert's planning rejects one that would reach anything else.
    pub touches: &'static [&'static str],
    /// Whether the move must follow the straight TCP line: a lift of what
    /// the hand holds by friction, which a joint-space path could first
    /// push down into the table (measured: 1 cm of slip).
    pub line_only: bool,
}

impl Waypoint {
    /// A collision-checked move.
    pub fn free(side: Side, pose: Isometry3<f64>, gripper_open: bool) -> Self {
        Self {
            side,
            pose,
            gripper_open,
            ignore_collisions: false,
            touches: &[],
            line_only: false,
        }
    }

    /// A move that ignores collisions, touching only the objects named in
    /// `touches`: the final approach of a grasp and moves of grasped
    /// (articulated) parts, as in PerAct's demos.
    pub fn contact(
        side: Side,
        pose: Isometry3<f64>,
        gripper_open: bool,
        touches: &'static [&'static str],
    ) -> Self {
        Self {
            side,
            pose,
            gripper_open,
            ignore_collisions: true,
            touches,
            line_only: false,
        }
    }

    /// This move, required to follow the straight TCP line.
    pub fn straight(self) -> Self {
        Self {
            line_only: true,
            ..self
        }
    }

    /// The bimanual action: this waypoint for its arm, the other arm's last
    /// commanded TCP pose (its measured one before its first keyframe) and
    /// gripper state, so that it stays where it was put: a hand pressing on
    /// something keeps pressing. The holding arm ignores collisions: when a
    /// load has pushed it more than the "already there" tolerance it only
    /// corrects in place, and what it holds may rest on the table (a
    /// collision-checked plan would refuse that goal).
    pub fn action(&self, scene: &Scene) -> KeyframeAction {
        let other = self.side.other();
        let held_at = scene
            .arm(other)
            .commanded_tcp
            .unwrap_or_else(|| tcp(scene, other));
        let hold = ArmAction::from_pose(&held_at, scene.arm(other).gripper_open, true);
        let this = ArmAction::from_pose(
            &canonical(&self.pose),
            self.gripper_open,
            self.ignore_collisions,
        );
        let arms = match self.side {
            Side::Left => [this, hold],
            Side::Right => [hold, this],
        };
        KeyframeAction { arms }
    }
}

/// `pose` as the simulator receives it in an action (position and a
/// normalised x y z w quaternion, `KeyframeAction::from_slice`), so that the
/// experts predict the motion layer from the very numbers it will get: IK
/// restarts land on different branches for targets a rounding apart.
pub fn canonical(pose: &Isometry3<f64>) -> Isometry3<f64> {
    let p = crate::convert::pose7(pose);
    let mut q = [p[3], p[4], p[5], p[6]];
    // Normalise until it no longer changes, so that `from_slice` normalising
    // it once more gives the same bits (a couple of rounds at most).
    for _ in 0..8 {
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        let next = q.map(|x| x / n);
        if next == q {
            break;
        }
        q = next;
    }
    let a = ArmAction {
        position: [p[0], p[1], p[2]],
        quaternion: q,
        gripper_open: false,
        ignore_collisions: false,
    };
    a.pose()
}

/// The TCP pose of `side`, measured.
pub fn tcp(scene: &Scene, side: Side) -> Isometry3<f64> {
    scene.arm(side).tcp_world(&scene.world)
}

/// The same pose moved by `d` (world frame).
pub fn shifted(pose: &Isometry3<f64>, d: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + d),
        pose.rotation,
    )
}

pub use crate::convert::yaw_of;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn placement_is_nearer_the_requested_arm() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for side in Side::BOTH {
            for _ in 0..50 {
                let [_, y] =
                    sample_position(&mut rng, side, [0.3, 0.5], [-0.3, 0.3], 0.02, |_, _| true)
                        .unwrap();
                assert_eq!(y > 0.0, side == Side::Left, "y = {y}");
            }
        }
        let e = sample_position(
            &mut rng,
            Side::Left,
            [0.3, 0.5],
            [-0.3, -0.1],
            0.0,
            |_, _| true,
        )
        .unwrap_err();
        assert!(e.to_string().contains("nearer the left arm"), "{e}");
    }

    #[test]
    fn horizontal_pinch_points_along_its_yaw_with_level_fingers() {
        for (yaw, up) in [(0.3, true), (-2.0, false)] {
            let r = horizontal_pinch(yaw, up);
            let z = r * Vector3::z();
            assert!((z - Vector3::new(yaw.cos(), yaw.sin(), 0.0)).norm() < 1e-12);
            assert!((r * Vector3::y()).z.abs() < 1e-12);
            assert!(((r * Vector3::x()).z - if up { 1.0 } else { -1.0 }).abs() < 1e-12);
        }
    }

    #[test]
    fn yaw_of_recovers_rotations_about_z() {
        for a in [-3.0, -1.0, 0.0, 0.5, 3.1] {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
            assert!((yaw_of(&q) - a).abs() < 1e-12, "{a}");
        }
    }
}
