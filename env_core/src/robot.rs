//! The robot description: the Panda URDF parsed into plain data (joint chain,
//! limits, inertials, gripper), plus the control constants the project uses.
//!
//! The URDF in `robots/panda/panda.urdf` is the single source of truth for the
//! kinematics: both the f64 kinematics (`kinematics.rs`) and the Rapier
//! multibodies (`scene.rs`) are built from it.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use crate::error::{Result, SimError};

/// Number of arm joints of a Panda.
pub const ARM_DOF: usize = 7;

/// Tool centre point offset along the hand's z axis (Franka's default, m).
pub const TCP_OFFSET: f64 = 0.1034;

/// MuJoCo Menagerie's home pose: elbow bent, hand pointing down. Menagerie's own literals
/// (1.5708, 0.7853), not pi/2 and pi/4: the scenes and stored demos start from exactly these.
#[allow(clippy::approx_constant)]
pub const HOME_Q: [f64; ARM_DOF] = [0.0, 0.0, 0.0, -1.5708, 0.0, 1.5708, -0.7853];

/// Position gains (Nm/rad) of the joint motors, as MuJoCo Menagerie's Panda.
pub const KP: [f64; ARM_DOF] = [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0];
/// Velocity gains (Nm s/rad) of the joint motors, as MuJoCo Menagerie's Panda.
pub const KD: [f64; ARM_DOF] = [450.0, 450.0, 350.0, 350.0, 200.0, 200.0, 200.0];
/// Rotor inertia added to each joint (kg m^2), as Menagerie.
pub const ARMATURE: f64 = 0.1;
/// Viscous joint damping (Nm s/rad), as Menagerie.
pub const JOINT_DAMPING: f64 = 1.0;

/// Finger motor gains (N/m, N s/m) and the squeezing force limit (N). The
/// Panda hand's continuous grasp force is 70 N.
pub const FINGER_KP: f64 = 2000.0;
pub const FINGER_KD: f64 = 100.0;
pub const FINGER_MAX_FORCE: f64 = 70.0;
/// How far past fully closed (m) a closed gripper drives its finger targets:
/// far enough that the position motor saturates at `FINGER_MAX_FORCE` on an
/// object of any width, which is how the Panda hand grasps (a force-limited
/// squeeze, not a position), and objects that are not attached are then held
/// by that force and friction alone.
pub const GRIP_OVERDRIVE: f64 = FINGER_MAX_FORCE / FINGER_KP + 0.005;
/// Reflected inertia (kg) of the finger drive (the hand's geared motor),
/// added to each finger joint. Without it the 15 g fingers are light next to
/// the 70 N squeeze: measured, the coupled fingers then drift 1.8 mm apart
/// and a held 15 g cube slips 4 mm in 2 s (0.7 mm with it).
pub const FINGER_ARMATURE: f64 = 0.2;
/// Friction coefficient of the finger pads (rubber-like; Rapier averages it
/// with the object's). 1.0 gives a 70 N squeeze at least 2 x 0.9 x 70 = 126 N
/// of holding force on the objects here (friction 0.8-1.0).
pub const FINGER_FRICTION: f64 = 1.0;

/// The default location of the Panda URDF, relative to the repository root.
pub fn default_urdf_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/panda/panda.urdf")
}

/// The URDF text compiled into the library, so that an installed wheel does
/// not depend on the source tree. Tests check it equals the file on disk.
pub const PANDA_URDF: &str = include_str!("../../robots/panda/panda.urdf");

/// One revolute joint of the arm chain.
#[derive(Debug, Clone)]
pub struct JointSpec {
    pub name: String,
    /// Pose of the joint frame in the parent link frame (URDF `<origin>`).
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: f64,
    pub max_effort: f64,
}

/// Mass and centre of mass of one rigid link, in its own frame.
#[derive(Debug, Clone, Copy)]
pub struct LinkMass {
    pub mass: f64,
    pub com: Vector3<f64>,
}

/// The two prismatic fingers (the second mimics the first).
#[derive(Debug, Clone)]
pub struct GripperSpec {
    /// Finger joint origins in the hand frame (left, right).
    pub origins: [Isometry3<f64>; 2],
    pub axes: [Unit<Vector3<f64>>; 2],
    pub lower: f64,
    pub upper: f64,
    pub max_velocity: f64,
    pub max_effort: f64,
}

/// A Panda arm as plain data, parsed from the URDF.
#[derive(Debug, Clone)]
pub struct ArmModel {
    pub joints: Vec<JointSpec>,
    /// link7 -> hand (the fixed flange and hand joints composed).
    pub link7_to_hand: Isometry3<f64>,
    /// hand -> TCP.
    pub hand_to_tcp: Isometry3<f64>,
    /// Masses of link1..link7 (index 0..6), then the hand with both fingers (7).
    pub masses: Vec<LinkMass>,
    pub gripper: GripperSpec,
    /// Link names in chain order: link0..link7, hand, left finger, right finger.
    pub link_names: Vec<String>,
    /// RGB colour of each link (its first visual's material), same order.
    pub link_colors: Vec<[f32; 3]>,
}

fn pose_of(origin: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = origin.xyz.0;
    let [r, p, yw] = origin.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yw),
    )
}

fn axis_of(axis: &urdf_rs::Axis) -> Unit<Vector3<f64>> {
    let [x, y, z] = axis.xyz.0;
    Unit::new_normalize(Vector3::new(x, y, z))
}

impl ArmModel {
    /// The compiled-in Panda URDF's model, parsed once per process: every arm of every scene
    /// (each reset builds two) reads it, and parsing the XML cost ~3 ms.
    pub fn panda() -> Result<Self> {
        static PANDA: OnceLock<std::result::Result<ArmModel, String>> = OnceLock::new();
        PANDA
            .get_or_init(|| {
                Self::from_urdf_str(PANDA_URDF, "<compiled-in panda.urdf>")
                    .map_err(|e| e.to_string())
            })
            .clone()
            .map_err(|reason| SimError::RobotDescription {
                path: "<compiled-in panda.urdf>".into(),
                reason,
            })
    }

    /// Parses a Panda-like URDF (7 revolute joints, a hand, two prismatic fingers).
    pub fn from_urdf_str(text: &str, path: &str) -> Result<Self> {
        let err = |reason: String| SimError::RobotDescription {
            path: path.to_string(),
            reason,
        };
        let robot = urdf_rs::read_from_string(text).map_err(|e| err(e.to_string()))?;
        let child_joints = |link: &str| -> Vec<&urdf_rs::Joint> {
            robot
                .joints
                .iter()
                .filter(|j| j.parent.link == link)
                .collect()
        };
        let link_by_name = |name: &str| robot.links.iter().find(|l| l.name == name);
        // The root is the link that is nobody's child.
        let root = robot
            .links
            .iter()
            .find(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
            .ok_or_else(|| err("no root link".into()))?;

        let mut joints = Vec::new();
        let mut masses = Vec::new();
        let mut link_names = vec![root.name.clone()];
        let mut pending_fixed = Isometry3::identity();
        let mut current = root.name.clone();
        let mass_of = |name: &str, offset: &Isometry3<f64>| -> Result<LinkMass> {
            let link = link_by_name(name)
                .ok_or_else(|| err(format!("joint names missing link '{name}'")))?;
            let com = offset * pose_of(&link.inertial.origin).translation.vector;
            Ok(LinkMass {
                mass: link.inertial.mass.value,
                com,
            })
        };
        // Walk the serial chain until the link that carries the fingers.
        loop {
            let children = child_joints(&current);
            if children.len() != 1 {
                break;
            }
            let j = children[0];
            match j.joint_type {
                urdf_rs::JointType::Revolute => {
                    joints.push(JointSpec {
                        name: j.name.clone(),
                        origin: pending_fixed * pose_of(&j.origin),
                        axis: axis_of(&j.axis),
                        lower: j.limit.lower,
                        upper: j.limit.upper,
                        max_velocity: j.limit.velocity,
                        max_effort: j.limit.effort,
                    });
                    pending_fixed = Isometry3::identity();
                    masses.push(mass_of(&j.child.link, &Isometry3::identity())?);
                    link_names.push(j.child.link.clone());
                }
                urdf_rs::JointType::Fixed => {
                    pending_fixed *= pose_of(&j.origin);
                }
                _ => {
                    return Err(err(format!(
                        "unexpected joint type in the arm chain at '{}'",
                        j.name
                    )))
                }
            }
            current = j.child.link.clone();
        }
        if joints.len() != ARM_DOF {
            return Err(err(format!(
                "expected {ARM_DOF} revolute arm joints, found {}",
                joints.len()
            )));
        }
        let hand = current.clone();
        let fingers = child_joints(&hand);
        let fingers: Vec<_> = fingers
            .into_iter()
            .filter(|j| j.joint_type == urdf_rs::JointType::Prismatic)
            .collect();
        if fingers.len() != 2 {
            return Err(err(format!(
                "expected 2 prismatic fingers on '{hand}', found {}",
                fingers.len()
            )));
        }
        let link7_to_hand = pending_fixed;
        // Hand and fingers move together for gravity purposes (fingers are 15 g).
        let hand_mass = mass_of(&hand, &link7_to_hand)?;
        let mut total = hand_mass.mass;
        let mut moment = hand_mass.com * hand_mass.mass;
        for f in &fingers {
            let m = mass_of(&f.child.link, &(link7_to_hand * pose_of(&f.origin)))?;
            total += m.mass;
            moment += m.com * m.mass;
        }
        masses.push(LinkMass {
            mass: total,
            com: moment / total,
        });
        link_names.push(hand.clone());
        for f in &fingers {
            link_names.push(f.child.link.clone());
        }
        let gripper = GripperSpec {
            origins: [pose_of(&fingers[0].origin), pose_of(&fingers[1].origin)],
            axes: [axis_of(&fingers[0].axis), axis_of(&fingers[1].axis)],
            lower: fingers[0].limit.lower,
            upper: fingers[0].limit.upper,
            max_velocity: fingers[0].limit.velocity,
            max_effort: fingers[0].limit.effort,
        };
        let link_colors = link_names
            .iter()
            .map(|name| {
                let visual = link_by_name(name).and_then(|l| l.visual.first());
                let material = visual.and_then(|v| v.material.as_ref());
                let rgba = material.and_then(|m| {
                    m.color.as_ref().map(|c| c.rgba.0).or_else(|| {
                        robot
                            .materials
                            .iter()
                            .find(|rm| rm.name == m.name)
                            .and_then(|rm| rm.color.as_ref().map(|c| c.rgba.0))
                    })
                });
                let [r, g, b, _] = rgba.unwrap_or([0.7, 0.7, 0.7, 1.0]);
                [r as f32, g as f32, b as f32]
            })
            .collect();
        Ok(Self {
            link_colors,
            joints,
            link7_to_hand,
            hand_to_tcp: Isometry3::translation(0.0, 0.0, TCP_OFFSET),
            masses,
            gripper,
            link_names,
        })
    }

    pub fn lower(&self) -> [f64; ARM_DOF] {
        std::array::from_fn(|i| self.joints[i].lower)
    }

    pub fn upper(&self) -> [f64; ARM_DOF] {
        std::array::from_fn(|i| self.joints[i].upper)
    }

    pub fn max_velocity(&self) -> [f64; ARM_DOF] {
        std::array::from_fn(|i| self.joints[i].max_velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compiled_in_urdf_matches_the_file() {
        let on_disk = std::fs::read_to_string(default_urdf_path()).unwrap();
        assert_eq!(on_disk, PANDA_URDF);
    }

    #[test]
    fn parses_the_panda() {
        let arm = ArmModel::panda().unwrap();
        assert_eq!(arm.joints.len(), 7);
        assert_eq!(arm.joints[3].upper, -0.0698);
        assert_eq!(arm.joints[6].max_effort, 12.0);
        assert_eq!(arm.gripper.upper, 0.04);
        assert_eq!(arm.link_names.len(), 11);
        assert_eq!(arm.masses.len(), 8);
    }

    #[test]
    fn malformed_urdf_is_an_error() {
        let e = ArmModel::from_urdf_str("<robot name='x'>", "bad.urdf").unwrap_err();
        assert!(matches!(e, SimError::RobotDescription { .. }), "{e}");
        let one_link = "<robot name='x'><link name='a'/></robot>";
        let e = ArmModel::from_urdf_str(one_link, "one.urdf").unwrap_err();
        assert!(e.to_string().contains("expected 7 revolute"), "{e}");
    }
}
