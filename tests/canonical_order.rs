//! `sum_order: canonical`: the bits of a run depend on the contacts alone,
//! not on how the particles are laid out or how the contacts were found.
//! The same packed bed, recirculating at 6000/min, run with another skin
//! (other lists, other rebuild times, other fast particles), another
//! reorder cadence, the particles stored in reverse order, and on 1 or 2
//! threads, ends with the same bits, particle by particle (by id), and the
//! same diagnostics. This is what a domain decomposition must preserve.
//! The list order, given the same variations, does not.

mod common;

use silo::config::{Config, SumOrder};
use silo::diagnostics::measure;
use silo::particles::PermuteScratch;
use silo::state::State;
use silo::step::{Phase, Simulation};

/// 0.25 s at 6000/min: 25 removals and reinsertions, fast particles.
const STEPS: u64 = 25_000;

fn input(order: &str, skin: f64, reorder_every: u32) -> Config {
    let extra = format!(
        "discharge: {{rate_per_min: 6000}}\nneighbor: {{skin: {skin}, reorder_every: {reorder_every}}}\nsum_order: {order}\nseed: 5\n"
    );
    common::silo_config(common::SMALL_SILO, 300, &extra)
}

fn packed() -> State {
    let (sim, _) = silo::pack::pack(&input("list", 0.003, 20), |_, _, _| {}).unwrap();
    sim.snapshot()
}

/// The stored state with its particles in reverse order.
fn reversed(mut s: State) -> State {
    let order: Vec<u32> = (0..s.particles.len() as u32).rev().collect();
    s.particles.permute(&order, &mut PermuteScratch::default());
    s.ref_pos.reverse();
    s
}

/// Each particle's position, velocity, spin and force bits, by id; the
/// log's scalars; the recirculation counts.
type Outcome = (Vec<[u64; 12]>, Vec<u64>, (u64, u64));

fn run(cfg: &Config, state: State, threads: usize) -> Outcome {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let scene = cfg.scene().unwrap();
        let mut sim = Simulation::resume(cfg, Phase::Production, scene, state);
        sim.enable_discharge(cfg, None).unwrap();
        for _ in 0..STEPS / 500 {
            sim.advance(500).unwrap();
        }
        let (d, _) = sim.recirculation.as_ref().unwrap();
        let counts = (d.removed, d.inserted);
        let p = &sim.particles;
        let by_id = common::bits_by_id(p);
        let diagnostics = if sim.slot_forces_current() {
            let d = measure(&sim);
            [
                d.mean_force,
                d.mean_speed,
                d.ke_trans,
                d.ke_rot,
                d.potential,
                d.elastic_normal,
                d.elastic_tangential,
                d.contacts_pp as f64,
            ]
            .iter()
            .map(|v| v.to_bits())
            .collect()
        } else {
            Vec::new()
        };
        (by_id, diagnostics, counts)
    })
}

#[test]
fn canonical_sums_give_the_same_bits_for_any_layout_and_list() {
    let bed = packed();
    let reference = run(&input("canonical", 0.003, 20), bed.clone(), 2);
    assert_eq!(input("canonical", 0.003, 20).sum_order, SumOrder::Canonical);
    let (removed, inserted) = reference.2;
    assert!(
        removed >= 20 && inserted >= 20,
        "recirculated: {removed} removed, {inserted} inserted"
    );
    assert_eq!(
        reference.1.len(),
        8,
        "the canonical order records every step"
    );
    for (what, cfg, state, threads) in [
        ("1 thread", input("canonical", 0.003, 20), bed.clone(), 1),
        (
            "a skin of 0.0015 m",
            input("canonical", 0.0015, 20),
            bed.clone(),
            2,
        ),
        (
            "reordering every 3 builds",
            input("canonical", 0.003, 3),
            bed.clone(),
            1,
        ),
        (
            "never reordering",
            input("canonical", 0.0045, 0),
            bed.clone(),
            2,
        ),
        (
            "the particles stored in reverse",
            input("canonical", 0.003, 20),
            reversed(bed.clone()),
            2,
        ),
    ] {
        let got = run(&cfg, state, threads);
        let differing = got
            .0
            .iter()
            .zip(&reference.0)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(
            differing, 0,
            "{what}: {differing} particles differ from the reference"
        );
        assert_eq!(got.1, reference.1, "{what}: the diagnostics differ");
        assert_eq!(got.2, reference.2, "{what}: the recirculation differs");
    }
}

#[test]
fn the_list_order_depends_on_the_layout() {
    // The control: what the canonical order is for. The same variations in
    // the list order change the bits (the run stays physical; only the
    // rounding of the sums moves, and the flow amplifies it).
    let bed = packed();
    let reference = run(&input("list", 0.003, 20), bed.clone(), 2);
    let other_skin = run(&input("list", 0.0015, 20), bed.clone(), 2);
    let reversed_bed = run(&input("list", 0.003, 20), reversed(bed), 2);
    for (what, got) in [
        ("another skin", other_skin),
        ("reversed storage", reversed_bed),
    ] {
        let differing = got
            .0
            .iter()
            .zip(&reference.0)
            .filter(|(a, b)| a != b)
            .count();
        assert!(differing > 0, "{what}: the list order gave the same bits");
    }
}
