//! Time parameterisation of joint paths within the velocity limits, and the joint path of a
//! straight TCP line.

use nalgebra::Isometry3;

use super::{dist, lerp, max_abs_diff};
use crate::kinematics::{IkOptions, JointVector};
use crate::robot::ARM_DOF;
use crate::scene::DT;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_joint_speed_is_the_scaled_limit_and_the_ends_are_at_rest() {
        let vmax = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
        let waypoints = vec![
            [0.0; ARM_DOF],
            [0.4, -0.2, 0.1, -0.3, 0.0, 0.5, 0.2],
            [0.9, 0.3, -0.4, -0.1, 0.6, 0.2, -0.8],
        ];
        let scale = 0.7;
        let traj = Trajectory::new(waypoints.clone(), &vmax, scale);
        let n = 20_000;
        let mut peak = 0.0f64;
        for k in 0..=n {
            let t = traj.duration() * k as f64 / n as f64;
            let (_, qd) = traj.sample(t);
            for i in 0..ARM_DOF {
                let r = qd[i].abs() / vmax[i];
                assert!(
                    r <= scale + 1e-6,
                    "joint {i} at {:.3} of its limit at t = {t}",
                    r
                );
                peak = peak.max(r);
            }
        }
        // The limiting joint reaches the scaled limit (within the sampling).
        assert!(peak > scale * 0.99, "peak {peak}");
        assert_eq!(traj.sample(0.0).1, [0.0; ARM_DOF]);
        let (q_end, qd_end) = traj.sample(traj.duration());
        assert_eq!(q_end, waypoints[2]);
        assert_eq!(qd_end, [0.0; ARM_DOF]);
        assert_eq!(traj.sample(0.0).0, waypoints[0]);
    }
}
