//! f64 kinematics of one arm, in its base frame: forward kinematics of every
//! link and of the tool centre point, the geometric Jacobian, gravity torques,
//! and a damped-least-squares inverse kinematics solver with joint limits and
//! restarts.
//!
//! Rapier simulates in f32; planning and IK run here in f64 so that the 1 mm /
//! 0.5 degree accuracy the policy's action interface promises is met with margin.

use nalgebra::{Isometry3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Result, SimError};
use crate::robot::{ArmModel, ARM_DOF};

pub type JointVector = [f64; ARM_DOF];
pub type Jacobian = SMatrix<f64, 6, ARM_DOF>;

/// World-frame gravity (m/s^2).
pub const GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Options of the inverse kinematics solver.
#[derive(Debug, Clone)]
pub struct IkOptions {
    /// Position tolerance (m).
    pub position_tolerance: f64,
    /// Orientation tolerance (rad).
    pub rotation_tolerance: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Attempts from random configurations after the seed's attempt fails.
    pub restarts: usize,
    /// Seed of the restart sampler (the solver is deterministic for a seed).
    pub rng_seed: u64,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            position_tolerance: 1e-4,
            rotation_tolerance: 1e-3,
            max_iterations: 200,
            restarts: 60,
            rng_seed: 0,
        }
    }
}

/// The arm's frames at one configuration (base frame).
#[derive(Debug, Clone)]
pub struct LinkFrames {
    /// link1..link7 frames (the frame of joint i is link i).
    pub links: [Isometry3<f64>; ARM_DOF],
    pub hand: Isometry3<f64>,
    pub tcp: Isometry3<f64>,
}

/// Kinematics of one Panda arm.
#[derive(Debug, Clone)]
pub struct Kinematics {
    pub model: ArmModel,
}

fn rotation_error(target: &UnitQuaternion<f64>, current: &UnitQuaternion<f64>) -> Vector3<f64> {
    // Axis-angle of target * current^-1, in the base frame.
    (target * current.inverse()).scaled_axis()
}

impl Kinematics {
    pub fn new(model: ArmModel) -> Self {
        Self { model }
    }

    pub fn panda() -> Result<Self> {
        Ok(Self::new(ArmModel::panda()?))
    }

    /// Frames of every link and of the TCP at configuration `q`.
    pub fn frames(&self, q: &JointVector) -> LinkFrames {
        let mut t = Isometry3::identity();
        let mut links = [Isometry3::identity(); ARM_DOF];
        for (i, j) in self.model.joints.iter().enumerate() {
            t = t * j.origin * UnitQuaternion::from_axis_angle(&j.axis, q[i]);
            links[i] = t;
        }
        let hand = t * self.model.link7_to_hand;
        let tcp = hand * self.model.hand_to_tcp;
        LinkFrames { links, hand, tcp }
    }

    /// Pose of the tool centre point in the base frame.
    pub fn fk(&self, q: &JointVector) -> Isometry3<f64> {
        self.frames(q).tcp
    }

    /// Geometric Jacobian of the TCP (rows: linear then angular velocity, base frame).
    pub fn jacobian_from(&self, frames: &LinkFrames) -> Jacobian {
        let p = frames.tcp.translation.vector;
        let mut jac = Jacobian::zeros();
        for i in 0..ARM_DOF {
            let z = frames.links[i].rotation * self.model.joints[i].axis.into_inner();
            let o = frames.links[i].translation.vector;
            let v = z.cross(&(p - o));
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jac
    }

    pub fn jacobian(&self, q: &JointVector) -> Jacobian {
        self.jacobian_from(&self.frames(q))
    }

    /// Joint torques that hold the arm (and `payload` kg at the TCP) against
    /// gravity at `q`, for a base whose world rotation is `base_rotation`.
    pub fn gravity_torques(
        &self,
        q: &JointVector,
        base_rotation: &UnitQuaternion<f64>,
        payload: f64,
    ) -> JointVector {
        let frames = self.frames(q);
        let g = base_rotation.inverse() * Vector3::from(GRAVITY);
        // Centres of mass of link1..7 (+hand on link7) in the base frame.
        let mut coms: Vec<(f64, Vector3<f64>)> = (0..ARM_DOF)
            .map(|i| {
                let m = self.model.masses[i];
                (m.mass, frames.links[i] * nalgebra::Point3::from(m.com))
            })
            .map(|(m, p): (f64, nalgebra::Point3<f64>)| (m, p.coords))
            .collect();
        let hand = self.model.masses[ARM_DOF];
        coms.push((
            hand.mass,
            (frames.links[ARM_DOF - 1] * nalgebra::Point3::from(hand.com)).coords,
        ));
        if payload > 0.0 {
            coms.push((payload, frames.tcp.translation.vector));
        }
        let mut tau = [0.0; ARM_DOF];
        for (j, t) in tau.iter_mut().enumerate() {
            let z = frames.links[j].rotation * self.model.joints[j].axis.into_inner();
            let o = frames.links[j].translation.vector;
            // Bodies beyond joint j: link j (index j) and after; the hand rides on link7.
            let torque: f64 = coms
                .iter()
                .enumerate()
                .filter(|(k, _)| *k >= j)
                .map(|(_, (m, c))| z.dot(&(c - o).cross(&(g * *m))))
                .sum();
            *t = -torque;
        }
        tau
    }

    /// Whether `q` is within the joint limits (with a tolerance).
    pub fn within_limits(&self, q: &JointVector, tol: f64) -> bool {
        self.model
            .joints
            .iter()
            .zip(q)
            .all(|(j, &v)| v >= j.lower - tol && v <= j.upper + tol)
    }

    fn clamp(&self, q: &mut JointVector) {
        for (v, j) in q.iter_mut().zip(&self.model.joints) {
            *v = v.clamp(j.lower, j.upper);
        }
    }

    /// One damped-least-squares attempt from `start`.
    fn solve_from(
        &self,
        target: &Isometry3<f64>,
        start: JointVector,
        opts: &IkOptions,
    ) -> Option<JointVector> {
        let mut q = start;
        self.clamp(&mut q);
        let target_rot = target.rotation;
        for _ in 0..opts.max_iterations {
            let frames = self.frames(&q);
            let dp = target.translation.vector - frames.tcp.translation.vector;
            let dr = rotation_error(&target_rot, &frames.tcp.rotation);
            if dp.norm() < opts.position_tolerance && dr.norm() < opts.rotation_tolerance {
                return Some(q);
            }
            let mut e = Vector6::zeros();
            // Limit the step so that the linearisation stays valid.
            let dp_c = if dp.norm() > 0.1 {
                dp * (0.1 / dp.norm())
            } else {
                dp
            };
            let dr_c = if dr.norm() > 0.4 {
                dr * (0.4 / dr.norm())
            } else {
                dr
            };
            e.fixed_rows_mut::<3>(0).copy_from(&dp_c);
            e.fixed_rows_mut::<3>(3).copy_from(&dr_c);
            let jac = self.jacobian_from(&frames);
            // Damping grows with the error (Levenberg-Marquardt-like): fast near the goal,
            // robust near singularities.
            let lambda2 = 1e-6 + 1e-3 * e.norm_squared();
            let jjt: Matrix6<f64> = jac * jac.transpose() + Matrix6::identity() * lambda2;
            let x = jjt.lu().solve(&e)?;
            let dq = jac.transpose() * x;
            for i in 0..ARM_DOF {
                q[i] += dq[i];
            }
            self.clamp(&mut q);
        }
        None
    }

    /// Inverse kinematics of the TCP pose `target` (base frame), starting from
    /// `seed` and then from random configurations. Deterministic for `opts.rng_seed`.
    pub fn ik(
        &self,
        target: &Isometry3<f64>,
        seed: &JointVector,
        opts: &IkOptions,
    ) -> Result<JointVector> {
        let t = target.translation.vector;
        if !t.iter().all(|v| v.is_finite()) || !target.rotation.coords.iter().all(|v| v.is_finite())
        {
            return Err(SimError::InvalidArgument("IK target is not finite".into()));
        }
        // Beyond this distance from the shoulder no configuration reaches.
        let shoulder = Vector3::new(0.0, 0.0, 0.333);
        let reach = (t - shoulder).norm();
        if reach > 1.2 {
            return Err(SimError::IkFailed(format!(
                "target is {reach:.3} m from the shoulder, beyond the arm's reach"
            )));
        }
        if let Some(q) = self.solve_from(target, *seed, opts) {
            return Ok(q);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(opts.rng_seed);
        for _ in 0..opts.restarts {
            let start: JointVector = std::array::from_fn(|i| {
                rng.random_range(self.model.joints[i].lower..=self.model.joints[i].upper)
            });
            if let Some(q) = self.solve_from(target, start, opts) {
                return Ok(q);
            }
        }
        let best = self.fk(seed);
        Err(SimError::IkFailed(format!(
            "no joint configuration within limits reaches position [{:.4}, {:.4}, {:.4}] (seed TCP at [{:.4}, {:.4}, {:.4}]) after {} attempts",
            t.x, t.y, t.z, best.translation.x, best.translation.y, best.translation.z, opts.restarts + 1
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Rotation3};
    use std::f64::consts::FRAC_PI_2;

    /// Franka's modified (Craig) DH table, independent of the URDF.
    fn dh_flange(q: &JointVector) -> Matrix4<f64> {
        let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088, 0.0];
        let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0, 0.107];
        let alpha = [
            0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, 0.0,
        ];
        let mut t = Matrix4::identity();
        for i in 0..8 {
            let th = if i < 7 { q[i] } else { 0.0 };
            let (ca, sa) = (alpha[i].cos(), alpha[i].sin());
            let (ct, st) = (th.cos(), th.sin());
            let m = Matrix4::new(
                ct,
                -st,
                0.0,
                a[i],
                st * ca,
                ct * ca,
                -sa,
                -d[i] * sa,
                st * sa,
                ct * sa,
                ca,
                d[i] * ca,
                0.0,
                0.0,
                0.0,
                1.0,
            );
            t *= m;
        }
        t
    }

    fn random_q(kin: &Kinematics, rng: &mut ChaCha8Rng) -> JointVector {
        std::array::from_fn(|i| {
            rng.random_range(kin.model.joints[i].lower..=kin.model.joints[i].upper)
        })
    }

    #[test]
    fn fk_matches_franka_dh_table() {
        let kin = Kinematics::panda().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // hand -> flange is the fixed -pi/4 yaw; TCP is 0.1034 along the hand z.
        let flange_to_hand =
            Rotation3::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_4);
        for _ in 0..100 {
            let q = random_q(&kin, &mut rng);
            let dh = dh_flange(&q);
            let frames = kin.frames(&q);
            let hand = frames.hand.to_homogeneous();
            let flange_pos = dh.fixed_view::<3, 1>(0, 3).into_owned();
            assert!((hand.fixed_view::<3, 1>(0, 3) - flange_pos).norm() < 1e-6);
            let dh_rot = dh.fixed_view::<3, 3>(0, 0).into_owned() * flange_to_hand.matrix();
            assert!((hand.fixed_view::<3, 3>(0, 0) - dh_rot).norm() < 1e-6);
            let tcp_dh = flange_pos + dh_rot * Vector3::new(0.0, 0.0, 0.1034);
            assert!((frames.tcp.translation.vector - tcp_dh).norm() < 1e-6);
        }
    }

    #[test]
    fn flange_at_zero_configuration() {
        let kin = Kinematics::panda().unwrap();
        let f = kin.frames(&[0.0; 7]).hand.translation.vector;
        assert!((f - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-9, "{f}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let kin = Kinematics::panda().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let q = random_q(&kin, &mut rng);
        let jac = kin.jacobian(&q);
        let h = 1e-7;
        for i in 0..7 {
            let mut qp = q;
            qp[i] += h;
            let dp = (kin.fk(&qp).translation.vector - kin.fk(&q).translation.vector) / h;
            assert!((dp - jac.fixed_view::<3, 1>(0, i)).norm() < 1e-5);
        }
    }

    #[test]
    fn ik_round_trips_200_random_reachable_poses() {
        let kin = Kinematics::panda().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let opts = IkOptions::default();
        let home = crate::robot::HOME_Q;
        for n in 0..200 {
            let q = random_q(&kin, &mut rng);
            let target = kin.fk(&q);
            let sol = kin
                .ik(
                    &target,
                    &home,
                    &IkOptions {
                        rng_seed: n,
                        ..opts.clone()
                    },
                )
                .unwrap_or_else(|e| panic!("pose {n}: {e}"));
            assert!(kin.within_limits(&sol, 1e-12));
            let got = kin.fk(&sol);
            let dp = (got.translation.vector - target.translation.vector).norm();
            let dr = got.rotation.angle_to(&target.rotation);
            assert!(
                dp <= 1e-3 && dr <= 0.5f64.to_radians(),
                "pose {n}: {dp} m, {dr} rad"
            );
        }
    }

    #[test]
    fn ik_reports_unreachable_poses() {
        let kin = Kinematics::panda().unwrap();
        let far = Isometry3::translation(2.0, 0.0, 0.5);
        let e = kin
            .ik(&far, &crate::robot::HOME_Q, &IkOptions::default())
            .unwrap_err();
        assert!(matches!(e, SimError::IkFailed(_)));
    }

    #[test]
    fn gravity_torques_vanish_for_vertical_arm_joint1() {
        let kin = Kinematics::panda().unwrap();
        let tau = kin.gravity_torques(&crate::robot::HOME_Q, &UnitQuaternion::identity(), 0.0);
        // Joint 1 axis is vertical: gravity exerts no torque on it.
        assert!(tau[0].abs() < 1e-9);
        assert!(tau[1].abs() > 1.0, "shoulder carries the arm: {tau:?}");
    }
}
