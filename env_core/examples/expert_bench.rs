//! Runs every task's scripted expert on a range of seeds (the acting arm
//! alternates with the seed) and prints, as a markdown table, the success rate
//! (the reference's check and the strict one), the worst slip of an object
//! held by friction in either hand, and the wall time per episode. Failed
//! episodes are listed on stderr.
//!
//! `cargo run --release -p env_core --example expert_bench [-- SEEDS [TASK]]`
//! (default: 50 seeds, all four tasks).

use std::time::Instant;

use env_core::arm::Side;
use env_core::sim::Sim;
use env_core::tasks::TaskKind;

struct Row {
    task: TaskKind,
    successes: usize,
    strict: usize,
    /// Worst slip (m) over all episodes and the seed it happened in.
    slip: (f64, u64),
    episodes: usize,
    keyframes: usize,
    times: Vec<f64>,
}

/// Runs one expert episode; returns (success, keyframes, why it stopped early).
fn episode(sim: &mut Sim, seed: u64) -> env_core::Result<(bool, usize, Option<String>)> {
    sim.reset(seed, None)?;
    while let Some(action) = sim.expert_action() {
        // As the environment receives it: flat values, parsed and normalised.
        let action = env_core::sim::KeyframeAction::from_slice(&action.to_vec())?;
        let report = sim.step(&action);
        if let Some(why) = report.failure() {
            return Ok((false, sim.episode_step(), Some(why)));
        }
        if sim.success() {
            break;
        }
    }
    Ok((sim.success(), sim.episode_step(), None))
}

fn main() -> env_core::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = match args.first() {
        Some(n) => n.parse().map_err(|_| {
            env_core::SimError::InvalidArgument(format!("SEEDS must be a count, got '{n}'"))
        })?,
        None => 50,
    };
    let tasks = match args.get(1) {
        Some(name) => vec![TaskKind::parse(name)?],
        None => TaskKind::ALL.to_vec(),
    };
    let mut rows = Vec::new();
    for task in tasks {
        let mut sim = Sim::new(task)?;
        let mut row = Row {
            task,
            successes: 0,
            strict: 0,
            slip: (0.0, 0),
            episodes: 0,
            keyframes: 0,
            times: Vec::new(),
        };
        for seed in 0..seeds {
            let start = Instant::now();
            let (ok, keyframes, why) = episode(&mut sim, seed)?;
            row.times.push(start.elapsed().as_secs_f64());
            row.episodes += 1;
            row.keyframes += keyframes;
            row.strict += sim.success_strict() as usize;
            if ok && !sim.success_strict() {
                eprintln!(
                    "{} seed {seed} ({} acting): reference success, strict check fails",
                    task.name(),
                    sim.acting_arm().name()
                );
            }
            let slip = Side::BOTH
                .map(|s| sim.max_slip(s))
                .into_iter()
                .fold(0.0, f64::max);
            if slip > row.slip.0 {
                row.slip = (slip, seed);
            }
            if ok {
                row.successes += 1;
            } else {
                eprintln!(
                    "{} seed {seed} ({} acting) failed: {}",
                    task.name(),
                    sim.acting_arm().name(),
                    why.unwrap_or_else(|| "goal not reached".into())
                );
            }
        }
        rows.push(row);
    }
    println!(
        "| task | success | strict | episodes | keyframes (mean) | worst slip mm (seed) | wall s / episode (mean) | wall s (max) |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let n = r.episodes.max(1) as f64;
        let mean = r.times.iter().sum::<f64>() / n;
        let max = r.times.iter().copied().fold(0.0, f64::max);
        println!(
            "| {} | {:.0}% | {:.0}% | {} | {:.1} | {:.1} ({}) | {:.3} | {:.3} |",
            r.task.name(),
            100.0 * r.successes as f64 / n,
            100.0 * r.strict as f64 / n,
            r.episodes,
            r.keyframes as f64 / n,
            r.slip.0 * 1e3,
            r.slip.1,
            mean,
            max
        );
    }
    Ok(())
}
