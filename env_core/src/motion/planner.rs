//! Joint-space planning: the straight joint line when it is free, else RRT-Connect and
//! shortcutting, all with the caller's seeded RNG (deterministic).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{dist, lerp, max_abs_diff, CollisionChecker, MotionConfig};
use crate::arm::Side;
use crate::kinematics::JointVector;
use crate::scene::Scene;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::ARM_DOF;
    use rand::SeedableRng;

    /// A wall in joint space: joint 0 may not cross 0 unless joint 1 is above 0.6.
    fn wall_free(a: &JointVector, b: &JointVector) -> bool {
        let n = (max_abs_diff(a, b) / 0.02).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let q = lerp(a, b, k as f64 / n as f64);
            q[0].abs() > 0.05 || q[1] > 0.6
        })
    }

    #[test]
    fn rrt_connect_goes_around_a_wall_and_shortcutting_keeps_the_path_free() {
        let cfg = MotionConfig::default();
        let (lower, upper) = ([-2.0; ARM_DOF], [2.0; ARM_DOF]);
        let mut start = [0.0; ARM_DOF];
        start[0] = -0.5;
        let mut goal = start;
        goal[0] = 0.5;
        assert!(
            !wall_free(&start, &goal),
            "the straight line crosses the wall"
        );
        let run = |seed: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut path = rrt_connect(&start, &goal, &lower, &upper, &wall_free, &cfg, &mut rng)
                .expect("a path");
            shortcut(&mut path, &wall_free, cfg.shortcut_attempts, &mut rng);
            path
        };
        let path = run(3);
        assert_eq!(path.first(), Some(&start));
        assert_eq!(path.last(), Some(&goal));
        assert!(path.windows(2).all(|w| wall_free(&w[0], &w[1])));
        assert!(path.iter().any(|q| q[1] > 0.6), "it goes over the wall");
        assert_eq!(path, run(3), "the same seed gives the same path");
    }

    #[test]
    fn rrt_connect_gives_up_within_its_budget_when_the_goal_is_walled_in() {
        let cfg = MotionConfig {
            rrt_iterations: 200,
            ..MotionConfig::default()
        };
        let never = |_: &JointVector, b: &JointVector| b[0] < 0.0;
        let mut goal = [0.0; ARM_DOF];
        goal[0] = 0.5;
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let start = [-0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(rrt_connect(
            &start,
            &goal,
            &[-2.0; ARM_DOF],
            &[2.0; ARM_DOF],
            &never,
            &cfg,
            &mut rng
        )
        .is_none());
    }
}
