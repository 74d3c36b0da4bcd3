//! Runs every task's scripted expert on a range of seeds and prints, per task, a digest of
//! the whole physical state (every body's pose and velocity, to the bit) after every keyframe
//! step. Two builds that print the same digests simulate the same episodes bit for bit: the
//! check behind a change to the physics that must not change any trajectory (the vendored
//! Rapier's mass matrix, `vendor/README.md`).
//!
//! `cargo run --release -p env_core --example state_digest [-- SEEDS [TASK]]` (default: 10
//! seeds, all four tasks).

use env_core::sim::Sim;
use env_core::tasks::TaskKind;

/// FNV-1a, 64 bits: enough to tell two streams of floats apart.
struct Digest(u64);

impl Digest {
    fn add(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x100_0000_01b3);
        }
    }
}

/// Every body's pose and velocity (`Sim::state_vector`: f32 values widened to f64, exactly).
fn add_state(digest: &mut Digest, sim: &Sim) {
    for v in sim.state_vector() {
        digest.add(&v.to_bits().to_le_bytes());
    }
}

fn main() -> env_core::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = match args.first() {
        Some(n) => n.parse().map_err(|_| {
            env_core::SimError::InvalidArgument(format!("SEEDS must be a count, got '{n}'"))
        })?,
        None => 10,
    };
    let tasks = match args.get(1) {
        Some(name) => vec![TaskKind::parse(name)?],
        None => TaskKind::ALL.to_vec(),
    };
    for task in tasks {
        let mut sim = Sim::new(task)?;
        let mut digest = Digest(0xcbf2_9ce4_8422_2325);
        let (mut keyframes, mut successes) = (0, 0);
        for seed in 0..seeds {
            sim.reset(seed, None)?;
            add_state(&mut digest, &sim);
            while let Some(action) = sim.expert_action() {
                let report = sim.step(&action);
                keyframes += 1;
                add_state(&mut digest, &sim);
                if report.failure().is_some() || sim.success() {
                    break;
                }
            }
            successes += sim.success() as usize;
        }
        println!(
            "{}: {seeds} seeds, {keyframes} keyframes, {successes} successes, digest {:016x}",
            task.name(),
            digest.0
        );
    }
    Ok(())
}
