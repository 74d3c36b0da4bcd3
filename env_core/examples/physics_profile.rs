//! Steps the physics of one task's scene (after reset, motors holding) and prints the
//! steps per second and Rapier's own timing counters: where a physics step goes.
//!
//! `cargo run --release -p env_core --example physics_profile [-- TASK [STEPS]]`

use std::time::Instant;

use env_core::sim::Sim;
use env_core::tasks::TaskKind;

fn main() -> env_core::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let names: Vec<&str> = match args.get(1) {
        Some(t) if !t.is_empty() => vec![t.as_str()],
        _ => TaskKind::ALL.iter().map(|t| t.name()).collect(),
    };
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5000);
    for name in names {
        let mut sim = Sim::new(TaskKind::parse(name)?)?;
        sim.reset(0, None)?;
        sim.step_physics(100);
        let start = Instant::now();
        sim.step_physics(steps);
        let dt = start.elapsed().as_secs_f64();
        if std::env::var("DUMP").is_ok() {
            dump_contacts(&sim);
        }
        println!(
            "{name}: {steps} steps in {dt:.3} s = {:.0} steps/s ({:.1} us/step)",
            steps as f64 / dt,
            dt / steps as f64 * 1e6
        );
    }
    Ok(())
}

/// Prints the contact pairs of the current state: collider segments, whether touching, points.
#[allow(dead_code)]
pub fn dump_contacts(sim: &Sim) {
    let scene = &sim.scene;
    let names = scene.segment_names();
    let seg = |h| {
        scene
            .appearance
            .get(&h)
            .map(|a| names[a.segment as usize].clone())
            .unwrap_or_else(|| "?".into())
    };
    let (mut pairs, mut active, mut points) = (0, 0, 0);
    for p in scene.world.narrow_phase.contact_pairs() {
        pairs += 1;
        let n: usize = p.manifolds().iter().map(|m| m.points.len()).sum();
        let solver: usize = p
            .manifolds()
            .iter()
            .map(|m| m.data.solver_contacts.len())
            .sum();
        if p.has_any_active_contact() {
            active += 1;
            points += solver;
            println!(
                "  {} - {}: {n} points, {solver} solver contacts",
                seg(p.collider1),
                seg(p.collider2)
            );
        }
    }
    println!("  {pairs} pairs, {active} active, {points} solver contacts");
}
