//! Keyframe motion, the action interface of PerAct / VoxAct-B: a target TCP
//! pose is turned into joint motion by IK, a collision-checked joint path
//! (straight line first, RRT-Connect when it collides, then shortcutting), a
//! time parameterisation within the joint velocity limits, and execution by
//! the joint motors. Every failure is an outcome, never a panic.

//!
//! In parts: [`collision`] (the arm against the scene at hypothetical configurations),
//! [`planner`] (straight joint line, RRT-Connect, shortcutting), [`trajectory`] (the time
//! parameterisation, and the Cartesian line), [`execute`] (the motors and the gripper); this
//! module decides between them ([`move_to`]).

mod collision;
mod execute;
mod planner;
mod trajectory;

use nalgebra::Isometry3;
use rand_chacha::ChaCha8Rng;

pub use collision::CollisionChecker;
pub use execute::{actuate_gripper, execute};
pub use planner::plan;
pub use trajectory::{cartesian_path, Trajectory};

use crate::arm::Side;
use crate::kinematics::{IkOptions, JointVector};
use crate::scene::Scene;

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

/// Largest per-joint difference (rad).
pub(crate) fn max_abs_diff(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The point `t` of the way from `a` to `b`.
pub(crate) fn lerp(a: &JointVector, b: &JointVector, t: f64) -> JointVector {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

/// Euclidean joint-space distance.
pub(crate) fn dist(a: &JointVector, b: &JointVector) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// How a move from `q0` to `target` goes, as [`move_to`] decides it: IK of the target first
/// (seeded by `q0`; its restarts draw from a fixed seed, so the same goal for the same start
/// whoever asks), then the straight TCP line when IK follows it and, for a collision-checked
/// move, it is free (what pulling a drawer or turning a lid needs); else a joint-space plan, to
/// the line's end when that is free (the branch the arm is on), else to the IK goal. The one
/// decision path: the experts' cost estimates (`tasks::common::plan_cost`) call it too.
#[derive(Debug, Clone, PartialEq)]
pub enum Route {
    /// The joint path of the straight TCP line (start first).
    Line(Vec<JointVector>),
    /// A joint-space plan must reach this configuration.
    PlanTo(JointVector),
}

/// See [`Route`]; `Err` when IK finds no configuration for the target.
pub fn route(
    kin: &crate::kinematics::Kinematics,
    base: &Isometry3<f64>,
    checker: &CollisionChecker<'_>,
    q0: &JointVector,
    target: &Isometry3<f64>,
    ignore_collisions: bool,
    cfg: &MotionConfig,
) -> Result<Route, String> {
    let goal = kin
        .ik(&(base.inverse() * target), q0, &IkOptions::default())
        .map_err(|e| e.to_string())?;
    let current = base * kin.fk(q0);
    let cartesian = cartesian_path(kin, base, q0, &current, target);
    let line_free = |p: &Vec<JointVector>| {
        ignore_collisions
            || p.windows(2)
                .all(|w| checker.segment_free(&w[0], &w[1], cfg.check_resolution))
    };
    if let Some(p) = cartesian.as_ref().filter(|p| line_free(p)) {
        return Ok(Route::Line(p.clone()));
    }
    let line_end = cartesian
        .as_ref()
        .and_then(|p| p.last().copied())
        .filter(|q| ignore_collisions || checker.collision_at(q).is_none());
    Ok(Route::PlanTo(line_end.unwrap_or(goal)))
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
    let checker = CollisionChecker::new(scene, side, cfg);
    let path = match route(
        &arm.kin,
        &arm.base,
        &checker,
        &q0,
        target,
        ignore_collisions,
        cfg,
    ) {
        Err(e) => return MoveOutcome::Unreachable(e),
        Ok(Route::Line(p)) => p,
        Ok(Route::PlanTo(goal)) => match plan(scene, side, &goal, ignore_collisions, cfg, rng) {
            Ok(p) => p,
            Err(e) => return MoveOutcome::PlanningFailed(e),
        },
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
