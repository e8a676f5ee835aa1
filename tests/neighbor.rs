//! The cell-grid Verlet list against the brute-force oracle, and the
//! workspace rule: rebuilding the lists from the stored state changes no bit.

mod common;
use common::*;
use silo::math::Vec3;
use silo::neighbor::brute_force_pairs;
use silo::step::{Phase, Simulation};

fn cloud(n: usize, seed: u64) -> Vec<Vec3> {
    let mut s = seed;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pos: Vec<Vec3> = Vec::new();
    while pos.len() < n {
        let p = Vec3::new(
            0.007 + 0.046 * rnd(),
            0.007 + 0.186 * rnd(),
            0.007 + 0.186 * rnd(),
        );
        if pos.iter().all(|q| (q - p).norm() > 0.0121) {
            pos.push(p);
        }
    }
    pos
}

#[test]
fn verlet_list_equals_brute_force() {
    let cfg = box_config(0.06, 0.2, 0.2, 0.9, 0.3, [0.0, 0.0, -9.81], 800);
    let sim = sim_with(&cfg, cloud(800, 7), vec![Vec3::zeros(); 800]);
    let got: Vec<(u32, u32)> = sim.lists.pairs.iter().map(|s| (s.i, s.j)).collect();
    let want = brute_force_pairs(&sim.particles.pos, sim.lists.cutoff);
    assert!(want.len() > 500, "the test needs pairs: {}", want.len());
    assert_eq!(got, want);
    // Every particle's own pairs are contiguous and the reverse index is complete.
    for (k, s) in sim.lists.pairs.iter().enumerate() {
        let own = sim.lists.pair_start[s.i as usize]..sim.lists.pair_start[s.i as usize + 1];
        assert!(own.contains(&(k as u32)));
        let rev = &sim.lists.rev[sim.lists.rev_start[s.j as usize] as usize
            ..sim.lists.rev_start[s.j as usize + 1] as usize];
        assert!(rev.contains(&(k as u32)));
    }
}

fn assert_same(a: &Simulation, b: &Simulation) {
    let (p, q) = (&a.particles, &b.particles);
    assert_eq!(p.id, q.id, "particle order differs");
    for k in 0..p.len() {
        for (name, x, y) in [
            ("position", p.pos[k], q.pos[k]),
            ("velocity", p.vel[k], q.vel[k]),
            ("angular velocity", p.omega[k], q.omega[k]),
        ] {
            let bits = |v: Vec3| v.map(|c| c.to_bits());
            assert_eq!(
                bits(x),
                bits(y),
                "{name} of particle id {} differs: {x:?} vs {y:?}",
                p.id[k]
            );
        }
    }
    assert_eq!(
        a.lists.history(&p.id),
        b.lists.history(&q.id),
        "springs differ"
    );
}

/// A falling, colliding cloud: every mechanism (rebuilds, reorders, springs).
pub fn pour() -> Simulation {
    let mut cfg = box_config(0.06, 0.2, 0.2, 0.9, 0.3, [0.0, 0.0, -9.81], 800);
    cfg.neighbor.reorder_every = 3;
    sim_with(&cfg, cloud(800, 11), vec![Vec3::new(0.0, 0.1, -0.5); 800])
}

#[test]
fn dropping_the_workspace_changes_no_bit() {
    let mut straight = pour();
    let mut resumed = pour();
    straight.advance(6000).unwrap();
    resumed.advance(3000).unwrap();
    assert!(
        resumed.rebuilds() > 3,
        "the test needs rebuilds and reorders"
    );
    let cfg = box_config(0.06, 0.2, 0.2, 0.9, 0.3, [0.0, 0.0, -9.81], 800);
    let mut cfg = cfg;
    cfg.neighbor.reorder_every = 3;
    let state = resumed.snapshot();
    let scene = resumed.scene().clone();
    let mut again = Simulation::resume(&cfg, Phase::Production, scene, state);
    again.advance(3000).unwrap();
    assert_same(&straight, &again);
}

#[test]
fn same_bytes_on_1_2_and_4_threads() {
    let run = |threads| {
        silo::threads::with_threads(threads, || {
            let mut s = pour();
            s.advance(4000).unwrap();
            s
        })
    };
    let one = run(1);
    assert_same(&one, &run(2));
    assert_same(&one, &run(4));
}

/// The fused steps of `advance(n)` (each step's sums take the next step's
/// first half kick and drift) through rebuilds and reorders give the bits
/// of `advance(1)` calls.
#[test]
fn fused_steps_match_single_steps_through_rebuilds() {
    let (mut single, mut fused) = (pour(), pour());
    for _ in 0..3000 {
        single.advance(1).unwrap();
    }
    fused.advance(1000).unwrap();
    fused.advance(1).unwrap();
    fused.advance(1999).unwrap();
    assert!(
        single.rebuilds() > 6,
        "the test needs rebuilds and reorders"
    );
    assert_eq!(single.rebuilds(), fused.rebuilds());
    assert_same(&single, &fused);
    let bits = |v: &[Vec3]| v.iter().map(|x| x.map(|c| c.to_bits())).collect::<Vec<_>>();
    assert_eq!(bits(&single.particles.force), bits(&fused.particles.force));
    assert_eq!(
        bits(&single.particles.torque),
        bits(&fused.particles.torque)
    );
}

/// The diagnostics add their tasks' partial sums in task order: the same
/// bits on any thread count, and the same scalars as a plain serial sum.
#[test]
fn diagnostics_are_the_same_on_1_2_and_4_threads() {
    let mut sim = pour();
    sim.advance(4000).unwrap();
    let on = |t| silo::threads::with_threads(t, || silo::diagnostics::measure(&sim));
    let one = on(1);
    assert!(
        sim.lists.pairs.len() > 2048 && sim.particles.len() > 512,
        "several tasks of 1024 slots and of 512 particles"
    );
    assert!(one.contacts_pp > 100 && one.contacts_wall > 10, "{one:?}");
    let bits = |d: &silo::diagnostics::Diagnostics| format!("{d:?}");
    assert_eq!(bits(&one), bits(&on(2)));
    assert_eq!(bits(&one), bits(&on(4)));
    // Against a plain serial sum over the particles.
    let p = &sim.particles;
    let n = p.len() as f64;
    let speed: f64 = p.vel.iter().map(|v| v.norm()).sum::<f64>() / n;
    let ke: f64 = p
        .vel
        .iter()
        .map(|v| 0.5 * sim.kind().mass * v.norm_squared())
        .sum();
    assert!(
        (one.mean_speed - speed).abs() <= 1e-12 * speed,
        "{} vs {speed}",
        one.mean_speed
    );
    assert!(
        (one.ke_trans - ke).abs() <= 1e-12 * ke,
        "{} vs {ke}",
        one.ke_trans
    );
}

/// The pair kernels add onto zeroed chunk arrays without zeroing them: the
/// per-particle sums zero every entry as they read it. After steps (and
/// rebuilds), every entry is zero again.
#[test]
fn the_sums_leave_the_chunk_arrays_zeroed() {
    let mut sim = pour();
    sim.advance(2500).unwrap();
    sim.advance(1).unwrap();
    let sums = &sim.contact_forces.chunk_sums;
    assert!(sums.chunks() > 0 && sim.rebuilds() > 3);
    let zero = silo::forces::PairSum::default();
    let left = sums.sums.iter().filter(|e| **e != zero).count();
    assert_eq!(left, 0, "{left} of {} entries not zeroed", sums.sums.len());
}
