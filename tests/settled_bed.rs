//! A bed settled under gravity with no discharge stays at rest, and packing
//! is deterministic for a seed.

mod common;

use silo::diagnostics::measure;

fn small_bed(seed: u64) -> silo::config::Config {
    common::silo_config(
        common::SMALL_SILO,
        400,
        &format!("packing: {{rest_mean_speed: 2.0e-5, rest_max_speed: 1.0e-3}}\nseed: {seed}\n"),
    )
}

#[test]
fn settled_bed_stays_at_rest() {
    let cfg = small_bed(3);
    let (mut sim, stats) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    println!("{stats:?}");
    // A random loose-to-dense packing of frictional spheres: solid fraction
    // between random loose (0.55 less wall loss) and random close (0.64),
    // 4 to 6 contacts per particle.
    assert!(
        stats.bulk_fraction > 0.5 && stats.bulk_fraction < 0.64,
        "{stats:?}"
    );
    assert!(
        stats.coordination > 3.5 && stats.coordination < 6.0,
        "{stats:?}"
    );
    // Overlaps: with k_n = 1e4 N/m the bed's own weight gives a median near
    // 0.1 % of d and a tail of force chains at ~10x the median, so 1 % of d
    // cannot hold at this stiffness; 2 % bounds this 0.16 m bed.
    assert!(stats.max_overlap_d < 0.02, "{stats:?}");
    assert!(
        stats.bed_height > 0.1 && stats.bed_height < 0.2,
        "{stats:?}"
    );
    let mut speeds = Vec::new();
    for _ in 0..30 {
        sim.run_steps(1000).unwrap();
        speeds.push(measure(&sim).mean_speed);
    }
    println!("mean speeds every 0.01 s: {speeds:?}");
    // Issue's bound: the mean speed decays below 1e-5 m/s and stays there
    // (here: over the last 0.15 s of 0.3 s of production steps).
    assert!(speeds[15..].iter().all(|&v| v < 1e-5), "{speeds:?}");
    for p in &sim.particles.pos {
        assert!(sim.scene.contains(p), "particle outside the walls at {p:?}");
    }
}

#[test]
fn packing_is_deterministic_for_a_seed_and_differs_between_seeds() {
    let a = silo::pack::pack(&small_bed(5), |_, _, _| {}).unwrap().0;
    let b = silo::pack::pack(&small_bed(5), |_, _, _| {}).unwrap().0;
    let c = silo::pack::pack(&small_bed(6), |_, _, _| {}).unwrap().0;
    let bits = |s: &silo::step::Simulation| -> Vec<u64> {
        s.particles
            .pos
            .iter()
            .flat_map(|p| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
}
