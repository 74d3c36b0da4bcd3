//! Prints one expert episode keyframe by keyframe: each arm's outcome, what
//! each hand holds, slips, finger openings and every object's position, to
//! look at what an expert does.
//!
//! `cargo run --release -p env_core --example expert_trace -- TASK SEED [left|right]`

use env_core::arm::Side;
use env_core::sim::Sim;
use env_core::tasks::TaskKind;

fn main() -> env_core::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let task = TaskKind::parse(args.first().map(String::as_str).unwrap_or("open_jar"))?;
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let acting = args.get(2).map(|s| Side::parse(s)).transpose()?;
    let mut sim = Sim::new(task)?;
    sim.reset(seed, acting)?;
    println!(
        "{} seed {seed}, {} acting: {}",
        task.name(),
        sim.acting_arm().name(),
        sim.instruction()
    );
    let show = |sim: &Sim| {
        for o in &sim.scene.objects {
            let pose = sim.scene.body_pose(o.body);
            let p = pose.translation.vector;
            let tilt = (pose.rotation * nalgebra::Vector3::z())
                .z
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees();
            let yaw = env_core::tasks::common::yaw_of(&pose.rotation).to_degrees();
            print!(
                "  {} ({:.3} {:.3} {:.3} tilt {:.1} yaw {:.1})",
                o.name, p.x, p.y, p.z, tilt, yaw
            );
        }
        println!();
    };
    show(&sim);
    while let Some(action) = sim.expert_action() {
        let r = sim.step(&action);
        let arm = |s: Side| {
            let f = sim.finger_positions(s);
            format!(
                "{} {} {:.1}mm held={:?} slip={:.1}mm fingers={:.4}/{:.4}",
                s.name(),
                r.arms[s.index()].outcome.name(),
                r.arms[s.index()].position_error * 1e3,
                sim.held_object(s),
                sim.max_slip(s) * 1e3,
                f[0],
                f[1]
            )
        };
        println!(
            "k{} {} | {} | success={} strict={} {:?}",
            sim.episode_step(),
            arm(Side::Left),
            arm(Side::Right),
            sim.success(),
            sim.success_strict(),
            r.failure()
        );
        show(&sim);
        for s in Side::BOTH {
            for o in &sim.scene.objects {
                let f = sim.scene.contact_force(s, o.body);
                if f > 0.01 {
                    print!("  {} pushes {} with {:.1} N", s.name(), o.name, f);
                }
            }
        }
        let right_bodies = sim.scene.arm(Side::Right).bodies.clone();
        for c in &sim.scene.arm(Side::Left).colliders {
            for p in sim.scene.world.narrow_phase.contact_pairs_with(c.handle) {
                let other = if p.collider1 == c.handle {
                    p.collider2
                } else {
                    p.collider1
                };
                if let Some(b) = sim.scene.world.colliders[other].parent() {
                    if let Some(k) = right_bodies.iter().position(|x| *x == b) {
                        if p.total_impulse_magnitude() > 0.0 {
                            print!(
                                "  ARMS TOUCH: left link {} / right link {k} {:.1} N",
                                c.link,
                                p.total_impulse_magnitude() / (1.0 / 240.0)
                            );
                        }
                    }
                }
            }
        }
        println!();
        if r.failure().is_some() {
            break;
        }
    }
    Ok(())
}
