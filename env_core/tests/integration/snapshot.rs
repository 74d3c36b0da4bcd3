//! Snapshots restore the whole simulation bit for bit: in the middle of a grasp, after 500
//! physics steps, and through the rest of the episode (same reports, same expert, same state).

use env_core::arm::Side;
use env_core::sim::Sim;
use env_core::snapshot::Snapshot;
use env_core::tasks::{TaskKind, TaskOptions};

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Runs the expert until `stop` holds after a step (or the expert is done); the step count.
fn expert_until(sim: &mut Sim, stop: impl Fn(&Sim) -> bool) -> usize {
    let mut n = 0;
    while let Some(a) = sim.expert_action() {
        sim.step(&a);
        n += 1;
        if stop(sim) || sim.success() {
            break;
        }
    }
    n
}

fn report_key(sim: &mut Sim) -> Option<String> {
    let a = sim.expert_action()?;
    let r = sim.step(&a);
    Some(format!("{r:?}"))
}

#[test]
fn a_snapshot_mid_grasp_restores_bit_for_bit_and_the_episode_continues_identically() {
    for task in [TaskKind::OpenJar, TaskKind::HandOverItem] {
        let mut sim = Sim::new(task).unwrap();
        sim.reset(7, None).unwrap();
        let held = |s: &Sim| Side::BOTH.iter().any(|&side| s.held_object(side).is_some());
        assert!(expert_until(&mut sim, held) > 0);
        assert!(held(&sim), "{}: a hand holds an object", task.name());
        sim.step_physics(500);
        let bytes = sim.snapshot().to_bytes();
        let mut copy = Sim::from_snapshot(&Snapshot::from_bytes(&bytes).unwrap()).unwrap();
        assert_eq!(bits(&copy.state_vector()), bits(&sim.state_vector()));
        assert_eq!(copy.episode_step(), sim.episode_step());
        assert_eq!(
            copy.snapshot().to_bytes(),
            bytes,
            "a restored state snapshots the same"
        );
        // The rest of the episode: the same expert actions, reports and states.
        loop {
            let (a, b) = (report_key(&mut sim), report_key(&mut copy));
            assert_eq!(a, b);
            assert_eq!(bits(&copy.state_vector()), bits(&sim.state_vector()));
            if a.is_none() || sim.success() {
                break;
            }
        }
        assert_eq!(copy.success(), sim.success());
        // Restoring into an existing simulator of the task works too.
        let mut other = Sim::new(task).unwrap();
        other.reset(99, None).unwrap();
        other
            .restore(&Snapshot::from_bytes(&bytes).unwrap())
            .unwrap();
        let mut again = Sim::from_snapshot(&Snapshot::from_bytes(&bytes).unwrap()).unwrap();
        assert_eq!(bits(&other.state_vector()), bits(&again.state_vector()));
        assert_eq!(report_key(&mut other), report_key(&mut again));
    }
}

#[test]
fn bad_states_are_refused_with_the_reason() {
    let sim = Sim::new(TaskKind::OpenDrawer).unwrap();
    let bytes = sim.snapshot().to_bytes();
    let mut wrong = bytes.clone();
    wrong[0] ^= 0xff;
    for (cut, want) in [
        (&wrong[..], "magic"),
        (&bytes[..5], "ends early"),
        (&bytes[..bytes.len() - 1], "ends early"),
    ] {
        let err = Snapshot::from_bytes(cut).unwrap_err().to_string();
        assert!(err.contains(want), "{err}");
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(Snapshot::from_bytes(&longer)
        .unwrap_err()
        .to_string()
        .contains("after the last"));
    let mut jar = Sim::with_options(TaskKind::OpenJar, TaskOptions::default()).unwrap();
    let err = jar
        .restore(&Snapshot::from_bytes(&bytes).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("open_drawer") && err.contains("open_jar"),
        "{err}"
    );
}
