//! One simulated Panda: its Rapier multibody, the joint position motors with
//! gravity compensation, the gripper and RLBench-style grasping.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{
    ColliderHandle, FixedJointBuilder, ImpulseJointHandle, JointAxis, MotorModel,
    MultibodyDofCoupling, MultibodyIndex, RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d_urdf::{urdf_rs, UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::path::Path;
use std::sync::OnceLock;

use crate::convert::{from_pose, to_pose};
use crate::error::{Result, SimError};
use crate::kinematics::{JointVector, Kinematics};
use crate::robot::{self, ARM_DOF};

/// Which physical arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "left" => Ok(Side::Left),
            "right" => Ok(Side::Right),
            other => Err(SimError::UnknownArm(other.to_string())),
        }
    }

    pub fn other(self) -> Self {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// An object attached to a hand by a grasp.
#[derive(Debug, Clone)]
pub struct Grasp {
    pub body: RigidBodyHandle,
    pub joint: ImpulseJointHandle,
    /// Pose of the object in the hand frame at the moment of the grasp.
    pub hand_to_object: Isometry3<f64>,
}

/// One collider of the arm, for collision checking at hypothetical configurations.
#[derive(Debug, Clone, Copy)]
pub struct ArmCollider {
    pub handle: ColliderHandle,
    /// Index into the arm's links: 0 = link0, 1..=7 = link1..7, 8 = hand, 9/10 = fingers.
    pub link: usize,
}

/// A Panda in the physics world.
#[derive(Debug, Clone)]
pub struct Arm {
    pub side: Side,
    /// Base pose in the world frame.
    pub base: Isometry3<f64>,
    pub kin: Kinematics,
    multibody: MultibodyIndex,
    /// Multibody link ids of the 7 arm joints and the 2 fingers.
    joint_links: [usize; ARM_DOF],
    finger_links: [usize; 2],
    /// Rigid bodies in link order: link0..link7, hand, left finger, right finger.
    pub bodies: Vec<RigidBodyHandle>,
    pub colliders: Vec<ArmCollider>,
    /// Joint targets the motors track (before gravity compensation).
    pub q_target: JointVector,
    pub qd_target: JointVector,
    pub finger_target: f64,
    pub gripper_open: bool,
    pub grasp: Option<Grasp>,
    /// The TCP target (world) of the last keyframe this arm executed: where
    /// it is held, which differs from where it is when something resists it
    /// (a hand pressing on a cabinet top stops short of its target).
    pub commanded_tcp: Option<Isometry3<f64>>,
}

/// Index of the hand in `Arm::bodies`.
pub const HAND: usize = 8;
/// Indices of the fingers in `Arm::bodies`.
pub const FINGERS: [usize; 2] = [9, 10];
/// Centre of each fingertip's end face in its finger's frame (m), from the
/// URDF's finger pad boxes (0.022 x 0.02 x 0.054 centred at (0, +-0.01, 0.027)).
const FINGERTIPS: [[f64; 3]; 2] = [[0.0, 0.01, 0.054], [0.0, -0.01, 0.054]];

/// The compiled-in Panda URDF as Rapier's loader reads it (`UrdfRobot::from_str`: sanitized,
/// then parsed), once per process: a reset builds two arms, and the XML parse was ~3 ms each.
fn panda_urdf() -> Result<&'static urdf_rs::Robot> {
    static PANDA: OnceLock<std::result::Result<urdf_rs::Robot, String>> = OnceLock::new();
    PANDA
        .get_or_init(|| {
            UrdfRobot::from_str(
                robot::PANDA_URDF,
                UrdfLoaderOptions::default(),
                Path::new("."),
            )
            .map(|(_, robot)| robot)
            .map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|reason| SimError::RobotDescription {
            path: "panda.urdf".into(),
            reason: reason.clone(),
        })
}

impl Arm {
    /// Loads the Panda URDF into `world` as a reduced-coordinate multibody with a
    /// fixed base at `base`, at configuration `q` with the gripper open.
    pub fn spawn(
        world: &mut PhysicsWorld,
        side: Side,
        base: Isometry3<f64>,
        q: &JointVector,
    ) -> Result<Self> {
        let kin = Kinematics::panda()?;
        let open = kin.model.gripper.upper;
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            shift: to_pose(&base),
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..UrdfLoaderOptions::default()
        };
        let model = panda_urdf()?;
        let urdf = UrdfRobot::from_robot(model, options, Path::new("."));
        let link_names: Vec<String> = urdf
            .links
            .iter()
            .map(|l| model.links[l.urdf_link_index].name.clone())
            .collect();
        let handles = urdf.insert_using_multibody_joints(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let missing = |n: &str| SimError::RobotDescription {
            path: "panda.urdf".into(),
            reason: format!("link '{n}' missing after loading"),
        };
        let mut bodies = Vec::new();
        let mut colliders = Vec::new();
        for (li, name) in kin.model.link_names.iter().enumerate() {
            let idx = link_names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| missing(name))?;
            bodies.push(handles.links[idx].body);
            for c in &handles.links[idx].colliders {
                colliders.push(ArmCollider {
                    handle: c.handle,
                    link: li,
                });
            }
        }
        let link_id = |body: RigidBodyHandle| -> Result<(MultibodyIndex, usize)> {
            let l = world
                .multibody_joints
                .rigid_body_link(body)
                .ok_or_else(|| missing("multibody link"))?;
            Ok((l.multibody, l.id))
        };
        let (multibody, _) = link_id(bodies[1])?;
        let mut joint_links = [0; ARM_DOF];
        for (i, jl) in joint_links.iter_mut().enumerate() {
            *jl = link_id(bodies[i + 1])?.1;
        }
        let finger_links = [
            link_id(bodies[FINGERS[0]])?.1,
            link_id(bodies[FINGERS[1]])?.1,
        ];
        let mut arm = Self {
            side,
            base,
            kin,
            multibody,
            joint_links,
            finger_links,
            bodies,
            colliders,
            q_target: *q,
            qd_target: [0.0; ARM_DOF],
            finger_target: open,
            gripper_open: true,
            grasp: None,
            commanded_tcp: None,
        };
        arm.configure_motors(world);
        for c in arm.colliders.iter().filter(|c| FINGERS.contains(&c.link)) {
            world.colliders[c.handle].set_friction(robot::FINGER_FRICTION as f32);
        }
        arm.teleport(world, q, open);
        Ok(arm)
    }

    fn configure_motors(&self, world: &mut PhysicsWorld) {
        let joints = self.kin.model.joints.clone();
        let grip = self.kin.model.gripper.clone();
        let mb = world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("arm multibody exists");
        for (i, &lid) in self.joint_links.iter().enumerate() {
            let link = mb.link_mut(lid).expect("arm link exists");
            link.joint
                .data
                .set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            link.joint
                .data
                .set_motor_max_force(JointAxis::AngX, joints[i].max_effort as f32);
        }
        for &lid in &self.finger_links {
            let link = mb.link_mut(lid).expect("finger link exists");
            link.joint
                .data
                .set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
            link.joint.data.set_motor_max_force(
                JointAxis::LinX,
                robot::FINGER_MAX_FORCE.min(grip.max_effort) as f32,
            );
        }
        // The second finger mimics the first, as the hand's single drive makes
        // them: q_right = q_left. The pair then squeezes with one finger's
        // force each way and stays centred on what it holds.
        mb.add_dof_coupling(MultibodyDofCoupling {
            link1: self.finger_links[0],
            dof1: 0,
            axis1: 0,
            link2: self.finger_links[1],
            dof2: 0,
            axis2: 0,
            coeff: 1.0,
            offset: 0.0,
        });
        // Menagerie's armature and viscous damping on the arm joints; the
        // finger drive's reflected inertia on the fingers.
        for &lid in &self.joint_links {
            let dof = mb.link(lid).expect("arm link").assembly_id();
            mb.armature_mut()[dof] = robot::ARMATURE as f32;
            mb.damping_mut()[dof] = robot::JOINT_DAMPING as f32;
        }
        for &lid in &self.finger_links {
            let dof = mb.link(lid).expect("finger link").assembly_id();
            mb.armature_mut()[dof] = robot::FINGER_ARMATURE as f32;
        }
    }

    /// Sets the joint state directly (no dynamics): used at reset.
    pub fn teleport(&mut self, world: &mut PhysicsWorld, q: &JointVector, finger: f64) {
        let mb = world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("arm multibody exists");
        let mut disp = vec![0.0f32; mb.ndofs()];
        for (i, &lid) in self.joint_links.iter().enumerate() {
            let link = mb.link(lid).expect("arm link");
            disp[link.assembly_id()] = q[i] as f32 - link.joint.coords()[3];
        }
        for &lid in &self.finger_links {
            let link = mb.link(lid).expect("finger link");
            disp[link.assembly_id()] = finger as f32 - link.joint.coords()[0];
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        self.q_target = *q;
        self.qd_target = [0.0; ARM_DOF];
        self.finger_target = finger;
        world
            .bodies
            .propagate_modified_body_positions_to_colliders(&mut world.colliders);
    }

    /// Measured joint positions.
    pub fn q(&self, world: &PhysicsWorld) -> JointVector {
        let mb = world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("arm multibody exists");
        std::array::from_fn(|i| {
            mb.link(self.joint_links[i])
                .expect("arm link")
                .joint
                .coords()[3] as f64
        })
    }

    /// Measured joint velocities.
    pub fn qd(&self, world: &PhysicsWorld) -> JointVector {
        let mb = world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("arm multibody exists");
        std::array::from_fn(|i| {
            mb.joint_velocity(mb.link(self.joint_links[i]).expect("arm link"))[0] as f64
        })
    }

    /// Finger positions (left, right), 0 = closed, 0.04 = open.
    pub fn fingers(&self, world: &PhysicsWorld) -> [f64; 2] {
        let mb = world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("arm multibody exists");
        std::array::from_fn(|i| {
            mb.link(self.finger_links[i])
                .expect("finger link")
                .joint
                .coords()[0] as f64
        })
    }

    pub fn finger_velocities(&self, world: &PhysicsWorld) -> [f64; 2] {
        let mb = world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("arm multibody exists");
        std::array::from_fn(|i| {
            mb.joint_velocity(mb.link(self.finger_links[i]).expect("finger link"))[0] as f64
        })
    }

    /// TCP pose in the world frame, from the measured joints.
    pub fn tcp_world(&self, world: &PhysicsWorld) -> Isometry3<f64> {
        self.base * self.kin.fk(&self.q(world))
    }

    /// Pose of the hand body in the world (from Rapier).
    pub fn hand_pose(&self, world: &PhysicsWorld) -> Isometry3<f64> {
        from_pose(world.bodies[self.bodies[HAND]].position())
    }

    /// Writes the motor targets for the next physics step: the commanded joint
    /// positions shifted by the gravity torque / stiffness, so that the PD motor
    /// holds the commanded pose exactly in steady state (the Panda's own
    /// controller compensates gravity the same way, with a model).
    pub fn apply_motor_targets(&self, world: &mut PhysicsWorld, payload: f64) {
        let q = self.q(world);
        let tau = self.kin.gravity_torques(&q, &self.base.rotation, payload);
        let grip = &self.kin.model.gripper;
        // A closed gripper's target lies past fully closed (force-limited squeeze).
        let finger_target = self
            .finger_target
            .clamp(grip.lower - robot::GRIP_OVERDRIVE, grip.upper);
        let mb = world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("arm multibody exists");
        for (i, t) in tau.iter().enumerate().take(ARM_DOF) {
            let target = self.q_target[i] + t / robot::KP[i];
            let link = mb.link_mut(self.joint_links[i]).expect("arm link");
            link.joint.data.set_motor(
                JointAxis::AngX,
                target as f32,
                self.qd_target[i] as f32,
                robot::KP[i] as f32,
                robot::KD[i] as f32,
            );
        }
        for &lid in &self.finger_links {
            let link = mb.link_mut(lid).expect("finger link");
            link.joint.data.set_motor(
                JointAxis::LinX,
                finger_target as f32,
                0.0,
                robot::FINGER_KP as f32,
                robot::FINGER_KD as f32,
            );
        }
    }

    /// World poses of every arm link (same order as `bodies`) at configuration
    /// `q` and finger opening `finger`, from the f64 kinematics.
    pub fn link_poses_at(&self, q: &JointVector, finger: f64) -> Vec<Isometry3<f64>> {
        let f = self.kin.frames(q);
        let mut out = Vec::with_capacity(11);
        out.push(self.base);
        for l in &f.links {
            out.push(self.base * l);
        }
        let hand = self.base * f.hand;
        out.push(hand);
        let grip = &self.kin.model.gripper;
        for k in 0..2 {
            let slide = Translation3::from(grip.axes[k].into_inner() * finger);
            out.push(hand * grip.origins[k] * slide);
        }
        out
    }

    /// World positions of the centres of the two fingertips (the ends of the
    /// finger pads, on the gripper's closing axis side of each finger).
    pub fn fingertips(&self, world: &PhysicsWorld) -> [nalgebra::Point3<f64>; 2] {
        [0, 1].map(|k| {
            let pose = from_pose(world.bodies[self.bodies[FINGERS[k]]].position());
            pose * nalgebra::Point3::from(FINGERTIPS[k])
        })
    }

    /// How far the gripper is open: finger separation over the full opening (0..1).
    pub fn open_fraction(&self, world: &PhysicsWorld) -> f64 {
        let f = self.fingers(world);
        (f[0] + f[1]) / (2.0 * self.kin.model.gripper.upper)
    }

    /// The grasp attachment, if the hand holds a graspable object.
    pub fn holds(&self) -> Option<RigidBodyHandle> {
        self.grasp.as_ref().map(|g| g.body)
    }

    /// Attaches `body` to the hand with a rigid joint at their current relative pose.
    pub fn attach(&mut self, world: &mut PhysicsWorld, body: RigidBodyHandle) {
        let hand_body = self.bodies[HAND];
        let hand = from_pose(world.bodies[hand_body].position());
        let obj = from_pose(world.bodies[body].position());
        let rel = hand.inverse() * obj;
        let joint = FixedJointBuilder::new()
            .local_frame1(to_pose(&rel))
            .local_frame2(to_pose(&Isometry3::identity()))
            .contacts_enabled(false)
            .build();
        let joint = world.impulse_joints.insert(hand_body, body, joint, true);
        self.grasp = Some(Grasp {
            body,
            joint,
            hand_to_object: rel,
        });
    }

    /// Releases whatever the hand holds.
    pub fn release(&mut self, world: &mut PhysicsWorld) {
        if let Some(g) = self.grasp.take() {
            world.impulse_joints.remove(g.joint, true);
        }
    }
}

/// Rotation of the hand frame that points the gripper straight down (world -z),
/// fingers opening along world y. Convenient for scripted motions and tests.
pub fn top_down(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
        * UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw)
}
