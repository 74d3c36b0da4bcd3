//! The keyframe action of PerAct / VoxAct-B: per arm a world-frame TCP pose, the gripper
//! state and whether the move may ignore collisions. Plain data that both the episode logic
//! (`sim`) and the scripted experts (`tasks`) speak, so neither needs the other for it.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::arm::Side;
use crate::convert::pose7;
use crate::error::{Result, SimError};
use crate::scene;

/// Values per arm in an action: x, y, z, qx, qy, qz, qw, gripper_open, ignore_collisions.
pub const ARM_ACTION_DIM: usize = 9;
/// Values in a bimanual action (left arm first).
pub const ACTION_DIM: usize = 2 * ARM_ACTION_DIM;
/// Quaternions shorter than this cannot be normalised and are rejected.
pub const MIN_QUATERNION_NORM: f64 = 1e-6;

const FIELD_NAMES: [&str; ARM_ACTION_DIM] = [
    "x",
    "y",
    "z",
    "qx",
    "qy",
    "qz",
    "qw",
    "gripper_open",
    "ignore_collisions",
];

/// One arm's keyframe: a world-frame TCP pose and the two discrete flags.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmAction {
    pub position: [f64; 3],
    /// Unit quaternion, x y z w.
    pub quaternion: [f64; 4],
    pub gripper_open: bool,
    pub ignore_collisions: bool,
}

impl ArmAction {
    pub fn pose(&self) -> Isometry3<f64> {
        let [x, y, z] = self.position;
        let [qx, qy, qz, qw] = self.quaternion;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)),
        )
    }

    pub fn from_pose(pose: &Isometry3<f64>, gripper_open: bool, ignore_collisions: bool) -> Self {
        let p = pose7(pose);
        Self {
            position: [p[0], p[1], p[2]],
            quaternion: [p[3], p[4], p[5], p[6]],
            gripper_open,
            ignore_collisions,
        }
    }

    /// Whether the target lies in the documented workspace box.
    pub fn outside_workspace(&self) -> Option<String> {
        let inside = (0..3).all(|i| {
            self.position[i] >= scene::WORKSPACE_MIN[i]
                && self.position[i] <= scene::WORKSPACE_MAX[i]
        });
        (!inside).then(|| {
            format!(
                "target position [{:.3}, {:.3}, {:.3}] is outside the workspace [{:?} .. {:?}]",
                self.position[0],
                self.position[1],
                self.position[2],
                scene::WORKSPACE_MIN,
                scene::WORKSPACE_MAX
            )
        })
    }
}

/// A bimanual keyframe action.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyframeAction {
    pub arms: [ArmAction; 2],
}

impl KeyframeAction {
    /// Parses and validates the flat 18-value action. Quaternions are
    /// normalised; a (near-)zero quaternion, a wrong length or a non-finite
    /// value is an error naming the offending entry.
    pub fn from_slice(values: &[f64]) -> Result<Self> {
        if values.len() != ACTION_DIM {
            return Err(SimError::InvalidAction(format!(
                "expected {ACTION_DIM} values (per arm: {}; left arm first), got {}",
                FIELD_NAMES.join(", "),
                values.len()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(SimError::InvalidAction(format!(
                "{} {} is {} (index {i}); every value must be finite",
                Side::BOTH[i / ARM_ACTION_DIM].name(),
                FIELD_NAMES[i % ARM_ACTION_DIM],
                values[i]
            )));
        }
        let arm = |side: Side| -> Result<ArmAction> {
            let v = &values[side.index() * ARM_ACTION_DIM..(side.index() + 1) * ARM_ACTION_DIM];
            let q = [v[3], v[4], v[5], v[6]];
            let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < MIN_QUATERNION_NORM {
                return Err(SimError::InvalidAction(format!(
                    "{} quaternion has norm {norm:.2e}: a rotation needs a non-zero quaternion (x, y, z, w)",
                    side.name()
                )));
            }
            Ok(ArmAction {
                position: [v[0], v[1], v[2]],
                quaternion: q.map(|x| x / norm),
                gripper_open: v[7] > 0.5,
                ignore_collisions: v[8] > 0.5,
            })
        };
        Ok(Self {
            arms: [arm(Side::Left)?, arm(Side::Right)?],
        })
    }

    pub fn to_vec(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(ACTION_DIM);
        for a in &self.arms {
            out.extend(a.position);
            out.extend(a.quaternion);
            out.push(if a.gripper_open { 1.0 } else { 0.0 });
            out.push(if a.ignore_collisions { 1.0 } else { 0.0 });
        }
        out
    }
}
