//! Keyframe motion, the action interface of PerAct / VoxAct-B: a target TCP
//! pose is turned into joint motion by IK, a collision-checked joint path
//! (straight line first, RRT-Connect when it collides, then shortcutting), a
//! time parameterisation within the joint velocity limits, and execution by
//! the joint motors. Every failure is an outcome, never a panic.

use nalgebra::Isometry3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::Pose;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::parry::query;
use rapier3d::prelude::{ColliderHandle, SharedShape};

use crate::arm::{Side, HAND};
use crate::convert::{from_pose, to_pose};
use crate::kinematics::{IkOptions, JointVector};
use crate::robot::ARM_DOF;
use crate::scene::{Scene, DT};

/// Tunables of planning and execution.
#[derive(Debug, Clone)]
pub struct MotionConfig {
    /// Fraction of each joint's velocity limit used at the trajectory's peak.
    pub velocity_scale: f64,
    /// Joint-space resolution of collision checks along a path (rad).
    pub check_resolution: f64,
    /// RRT-Connect extension step (rad) and iteration budget.
    pub rrt_step: f64,
    pub rrt_iterations: usize,
    /// Shortcutting attempts on an RRT path.
    pub shortcut_attempts: usize,
    /// Longest time the motors get to settle at the goal (s).
    pub settle_time: f64,
    /// Tolerances for "reached" (m, rad).
    pub position_tolerance: f64,
    pub rotation_tolerance: f64,
    /// Longest time a gripper command may take (s).
    pub gripper_time: f64,
    /// Clearance (m) a collision-checked move keeps from everything: the
    /// motors lag the plan by millimetres while moving, so a path that
    /// grazes an obstacle in the plan hits it when executed (measured: a
    /// hand passing a cabinet's drawer fronts lifted the cabinet 1.2 cm).
    /// From the table top, which the arm approaches on purpose (a level hand
    /// beside a jar has its wrist 1 cm above it), `table_clearance`.
    pub clearance: f64,
    pub table_clearance: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        Self {
            velocity_scale: 0.7,
            check_resolution: 0.04,
            rrt_step: 0.15,
            rrt_iterations: 4000,
            shortcut_attempts: 60,
            settle_time: 0.6,
            position_tolerance: 0.005,
            rotation_tolerance: 2f64.to_radians(),
            gripper_time: 0.6,
            clearance: 0.01,
            table_clearance: 0.003,
        }
    }
}

/// What became of one arm's keyframe.
#[derive(Debug, Clone, PartialEq)]
pub enum MoveOutcome {
    /// The TCP ended within tolerance of the target.
    Reached,
    /// The target equals the current pose: nothing moved.
    AlreadyThere,
    /// IK found no configuration for the target.
    Unreachable(String),
    /// No collision-free path was found.
    PlanningFailed(String),
    /// The motion ran but the TCP stopped outside tolerance (blocked, e.g.).
    NotReached {
        position_error: f64,
        rotation_error: f64,
    },
}

impl MoveOutcome {
    pub fn name(&self) -> &'static str {
        match self {
            MoveOutcome::Reached => "reached",
            MoveOutcome::AlreadyThere => "already_there",
            MoveOutcome::Unreachable(_) => "unreachable",
            MoveOutcome::PlanningFailed(_) => "planning_failed",
            MoveOutcome::NotReached { .. } => "not_reached",
        }
    }

    pub fn is_success(&self) -> bool {
        matches!(self, MoveOutcome::Reached | MoveOutcome::AlreadyThere)
    }

    pub fn detail(&self) -> String {
        match self {
            MoveOutcome::Unreachable(s) | MoveOutcome::PlanningFailed(s) => s.clone(),
            MoveOutcome::NotReached {
                position_error,
                rotation_error,
            } => format!(
                "stopped {:.1} mm / {:.2} deg from the target",
                position_error * 1e3,
                rotation_error.to_degrees()
            ),
            _ => String::new(),
        }
    }
}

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

fn max_abs_diff(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn lerp(a: &JointVector, b: &JointVector, t: f64) -> JointVector {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

fn dist(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Bidirectional RRT-Connect in joint space with a seeded RNG (deterministic).
fn rrt_connect(
    start: &JointVector,
    goal: &JointVector,
    lower: &JointVector,
    upper: &JointVector,
    free: &dyn Fn(&JointVector, &JointVector) -> bool,
    cfg: &MotionConfig,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<JointVector>> {
    // Trees as (node, parent) lists.
    let mut trees: [Vec<(JointVector, usize)>; 2] =
        [vec![(*start, usize::MAX)], vec![(*goal, usize::MAX)]];
    let nearest = |tree: &Vec<(JointVector, usize)>, q: &JointVector| -> usize {
        let mut best = (f64::INFINITY, 0);
        for (i, (n, _)) in tree.iter().enumerate() {
            let d = dist(n, q);
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    };
    let steer = |from: &JointVector, to: &JointVector| -> JointVector {
        let d = dist(from, to);
        if d <= cfg.rrt_step {
            *to
        } else {
            lerp(from, to, cfg.rrt_step / d)
        }
    };
    let path_to_root = |tree: &Vec<(JointVector, usize)>, mut i: usize| -> Vec<JointVector> {
        let mut out = Vec::new();
        while i != usize::MAX {
            out.push(tree[i].0);
            i = tree[i].1;
        }
        out
    };
    for iter in 0..cfg.rrt_iterations {
        let (a, b) = if iter % 2 == 0 { (0, 1) } else { (1, 0) };
        let sample: JointVector = std::array::from_fn(|i| rng.random_range(lower[i]..=upper[i]));
        let na = nearest(&trees[a], &sample);
        let qa = steer(&trees[a][na].0, &sample);
        if !free(&trees[a][na].0, &qa) {
            continue;
        }
        trees[a].push((qa, na));
        let ia = trees[a].len() - 1;
        // Connect: grow tree b towards qa until it arrives or is blocked.
        let mut nb = nearest(&trees[b], &qa);
        loop {
            let from = trees[b][nb].0;
            let qb = steer(&from, &qa);
            if !free(&from, &qb) {
                break;
            }
            trees[b].push((qb, nb));
            nb = trees[b].len() - 1;
            if dist(&qb, &qa) < 1e-9 {
                let mut pa = path_to_root(&trees[a], ia);
                let pb = path_to_root(&trees[b], nb);
                pa.reverse();
                pa.extend(pb.into_iter().skip(1));
                if a == 1 {
                    pa.reverse();
                }
                return Some(pa);
            }
        }
    }
    None
}

/// Random shortcutting of a path (deterministic for the RNG).
fn shortcut(
    path: &mut Vec<JointVector>,
    free: &dyn Fn(&JointVector, &JointVector) -> bool,
    attempts: usize,
    rng: &mut ChaCha8Rng,
) {
    for _ in 0..attempts {
        if path.len() < 3 {
            return;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if free(&path[i], &path[j]) {
            path.drain(i + 1..j);
        }
    }
}

/// Plans a collision-free joint path from the arm's current configuration to
/// `goal`. Returns the waypoints (start first) or why planning failed.
pub fn plan(
    scene: &Scene,
    side: Side,
    goal: &JointVector,
    ignore_collisions: bool,
    cfg: &MotionConfig,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<JointVector>, String> {
    let start = scene.arm(side).q(&scene.world);
    if ignore_collisions {
        return Ok(vec![start, *goal]);
    }
    let checker = CollisionChecker::new(scene, side, cfg);
    if let Some(what) = checker.collision_at(goal) {
        return Err(format!("the goal configuration collides with {what}"));
    }
    // A start already in contact (resting on an object, say) may leave that contact.
    let start_in_collision = checker.collision_at(&start).is_some();
    let free = |a: &JointVector, b: &JointVector| -> bool {
        let n = (max_abs_diff(a, b) / cfg.check_resolution).ceil().max(1.0) as usize;
        (1..=n).all(|k| {
            let q = lerp(a, b, k as f64 / n as f64);
            (start_in_collision && dist(&q, &start) < 0.1) || checker.collision_at(&q).is_none()
        })
    };
    if free(&start, goal) {
        return Ok(vec![start, *goal]);
    }
    let kin = &scene.arm(side).kin;
    let mut path = rrt_connect(
        &start,
        goal,
        &kin.model.lower(),
        &kin.model.upper(),
        &free,
        cfg,
        rng,
    )
    .ok_or_else(|| {
        format!(
            "RRT-Connect found no collision-free path in {} iterations",
            cfg.rrt_iterations
        )
    })?;
    shortcut(&mut path, &free, cfg.shortcut_attempts, rng);
    Ok(path)
}

/// A time-parameterised joint trajectory through waypoints: one cubic
/// smoothstep over the whole path (zero velocity only at its ends), with the
/// path parameter split over the segments by their joint-space length, and
/// the duration chosen so that no joint exceeds its velocity limit.
pub struct Trajectory {
    waypoints: Vec<JointVector>,
    /// Path parameter (0..1) at each waypoint.
    knots: Vec<f64>,
    duration: f64,
}

impl Trajectory {
    pub fn new(waypoints: Vec<JointVector>, vmax: &JointVector, scale: f64) -> Self {
        let lengths: Vec<f64> = waypoints.windows(2).map(|w| dist(&w[0], &w[1])).collect();
        let total: f64 = lengths.iter().sum();
        let mut knots = vec![0.0];
        for l in &lengths {
            let last = *knots.last().expect("non-empty");
            knots.push(if total > 0.0 { last + l / total } else { 1.0 });
        }
        // Peak of the smoothstep's rate is 1.5 / T; joint i moves |dq_i| / du per unit of u.
        let mut rate: f64 = 0.0;
        for (k, w) in waypoints.windows(2).enumerate() {
            let du = knots[k + 1] - knots[k];
            if du > 0.0 {
                for i in 0..ARM_DOF {
                    rate = rate.max((w[1][i] - w[0][i]).abs() / du / (vmax[i] * scale));
                }
            }
        }
        let duration = (1.5 * rate).max(4.0 * DT);
        Self {
            waypoints,
            knots,
            duration,
        }
    }

    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Position and velocity at time `t`.
    pub fn sample(&self, t: f64) -> (JointVector, JointVector) {
        let last = *self.waypoints.last().expect("trajectory has waypoints");
        if self.waypoints.len() < 2 || t >= self.duration {
            return (last, [0.0; ARM_DOF]);
        }
        let s = (t / self.duration).clamp(0.0, 1.0);
        let u = 3.0 * s * s - 2.0 * s * s * s;
        let du_dt = (6.0 * s - 6.0 * s * s) / self.duration;
        let k = self
            .knots
            .windows(2)
            .position(|w| u <= w[1])
            .unwrap_or(self.knots.len() - 2);
        let (a, b) = (&self.waypoints[k], &self.waypoints[k + 1]);
        let span = (self.knots[k + 1] - self.knots[k]).max(1e-12);
        let f = ((u - self.knots[k]) / span).clamp(0.0, 1.0);
        (
            lerp(a, b, f),
            std::array::from_fn(|i| (b[i] - a[i]) / span * du_dt),
        )
    }
}

/// Joint waypoints that move the TCP along the straight line (and the
/// shortest rotation) from `from` to `to`, by IK at about 1 cm / 3 degree
/// spacing seeded by the previous solution. `None` when IK fails on the way
/// or the arm would have to jump (a branch change).
pub fn cartesian_path(
    kin: &crate::kinematics::Kinematics,
    base: &Isometry3<f64>,
    q0: &JointVector,
    from: &Isometry3<f64>,
    to: &Isometry3<f64>,
) -> Option<Vec<JointVector>> {
    let dp = (to.translation.vector - from.translation.vector).norm();
    let dr = from.rotation.angle_to(&to.rotation);
    let n = ((dp / 0.01).max(dr / 3f64.to_radians())).ceil().max(1.0) as usize;
    let opts = IkOptions {
        restarts: 0,
        max_iterations: 60,
        ..IkOptions::default()
    };
    let mut path = vec![*q0];
    for k in 1..=n {
        let t = k as f64 / n as f64;
        let pose = Isometry3::from_parts(
            from.translation
                .vector
                .lerp(&to.translation.vector, t)
                .into(),
            from.rotation.slerp(&to.rotation, t),
        );
        let prev = *path.last().expect("non-empty");
        let q = kin.ik(&(base.inverse() * pose), &prev, &opts).ok()?;
        if max_abs_diff(&q, &prev) > 0.25 {
            return None;
        }
        path.push(q);
    }
    Some(path)
}

/// Runs the motors along `traj`, then lets them settle at its end.
pub fn execute(scene: &mut Scene, side: Side, traj: &Trajectory, cfg: &MotionConfig) {
    let total = traj.duration();
    let n = (total / DT).ceil() as usize;
    for k in 1..=n {
        let (q, qd) = traj.sample(k as f64 * DT);
        let arm = scene.arm_mut(side);
        arm.q_target = q;
        arm.qd_target = qd;
        scene.step();
    }
    let goal = traj.sample(total).0;
    {
        let arm = scene.arm_mut(side);
        arm.q_target = goal;
        arm.qd_target = [0.0; ARM_DOF];
    }
    let settle_steps = (cfg.settle_time / DT) as usize;
    for _ in 0..settle_steps {
        let arm = scene.arm(side);
        let q = arm.q(&scene.world);
        let qd = arm.qd(&scene.world);
        if max_abs_diff(&q, &goal) < 1e-3 && qd.iter().all(|v| v.abs() < 0.05) {
            break;
        }
        scene.step();
    }
}

/// Opens or closes a gripper at the Panda hand's finger speed and waits until
/// the fingers stop (on the limit or on an object). Closing ramps the finger
/// targets to fully closed and then past it by `GRIP_OVERDRIVE`, so that the
/// fingers squeeze whatever is between them with the hand's force limit
/// (70 N); a graspable object is attached instead (RLBench's rule) and then
/// held where the fingers met it. Opening starts from where the fingers are.
pub fn actuate_gripper(scene: &mut Scene, side: Side, open: bool, cfg: &MotionConfig) {
    let grip = scene.arm(side).kin.model.gripper.clone();
    let squeeze = grip.lower - crate::robot::GRIP_OVERDRIVE;
    let goal = if open { grip.upper } else { squeeze };
    {
        let world = &scene.world;
        let fingers = scene.arm(side).fingers(world);
        let arm = scene.arm_mut(side);
        if arm.gripper_open == open {
            return;
        }
        arm.gripper_open = open;
        if open {
            arm.finger_target = arm.finger_target.max((fingers[0] + fingers[1]) / 2.0);
        }
    }
    let max_steps = (cfg.gripper_time / DT) as usize;
    let step = grip.max_velocity * DT;
    let mut still = 0;
    for _ in 0..max_steps {
        {
            let arm = scene.arm_mut(side);
            if !open && arm.grasp.is_some() {
                break;
            }
            let t = arm.finger_target;
            arm.finger_target = if open {
                (t + step).min(goal)
            } else if t - step > grip.lower {
                t - step
            } else {
                squeeze
            };
        }
        scene.step();
        let arm = scene.arm(side);
        let v = arm.finger_velocities(&scene.world);
        let at_target = (arm.finger_target - goal).abs() < 1e-9;
        still = if at_target && v.iter().all(|x| x.abs() < 1e-3) {
            still + 1
        } else {
            0
        };
        if still >= 3 {
            break;
        }
    }
}

/// Moves the TCP of `side` to `target` (world frame) and reports what happened.
pub fn move_to(
    scene: &mut Scene,
    side: Side,
    target: &Isometry3<f64>,
    ignore_collisions: bool,
    cfg: &MotionConfig,
    rng: &mut ChaCha8Rng,
) -> MoveOutcome {
    let arm = scene.arm(side);
    let q0 = arm.q(&scene.world);
    let current = arm.base * arm.kin.fk(&q0);
    let pos_err = |p: &Isometry3<f64>| (p.translation.vector - target.translation.vector).norm();
    let rot_err = |p: &Isometry3<f64>| p.rotation.angle_to(&target.rotation);
    if pos_err(&current) < 1e-3 && rot_err(&current) < 0.25f64.to_radians() {
        return MoveOutcome::AlreadyThere;
    }
    let local = arm.base.inverse() * target;
    // The IK restarts draw from a fixed seed: deterministic, and the same
    // goal for the same start whoever asks (the experts predict it).
    let goal = match arm.kin.ik(&local, &q0, &IkOptions::default()) {
        Ok(q) => q,
        Err(e) => return MoveOutcome::Unreachable(e.to_string()),
    };
    // A straight TCP line first (what pulling a drawer or turning a lid needs),
    // then a joint-space plan: to the line's end when IK follows the line but
    // the line collides (the branch the arm is on), else to the IK goal.
    let checker = CollisionChecker::new(scene, side, cfg);
    let cartesian = cartesian_path(&arm.kin, &arm.base, &q0, &current, target);
    let line_free = |p: &Vec<JointVector>| {
        ignore_collisions
            || p.windows(2)
                .all(|w| checker.segment_free(&w[0], &w[1], cfg.check_resolution))
    };
    let path = match cartesian.as_ref().filter(|p| line_free(p)) {
        Some(p) => p.clone(),
        None => {
            let line_end = cartesian
                .as_ref()
                .and_then(|p| p.last().copied())
                .filter(|q| ignore_collisions || checker.collision_at(q).is_none());
            match plan(
                scene,
                side,
                &line_end.unwrap_or(goal),
                ignore_collisions,
                cfg,
                rng,
            ) {
                Ok(p) => p,
                Err(e) => return MoveOutcome::PlanningFailed(e),
            }
        }
    };
    let vmax = scene.arm(side).kin.model.max_velocity();
    let traj = Trajectory::new(path, &vmax, cfg.velocity_scale);
    execute(scene, side, &traj, cfg);
    let reached = scene.arm(side).tcp_world(&scene.world);
    let (pe, re) = (pos_err(&reached), rot_err(&reached));
    if pe <= cfg.position_tolerance && re <= cfg.rotation_tolerance {
        MoveOutcome::Reached
    } else {
        MoveOutcome::NotReached {
            position_error: pe,
            rotation_error: re,
        }
    }
}
