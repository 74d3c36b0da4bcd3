//! Execution by the joint motors, and the gripper.

use super::{max_abs_diff, MotionConfig, Trajectory};
use crate::arm::Side;
use crate::robot::ARM_DOF;
use crate::scene::{Scene, DT};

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
