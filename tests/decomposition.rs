//! The bed in K slabs with ghosts (`decomp::Subdomains`, the protocol of
//! the MPI ranks run in one process) gives the bits of one simulation with
//! `sum_order: canonical`: every particle's position, velocity, spin and
//! force, through removals and reinsertions at 6000/min, for K = 1 to 4,
//! with particles moving between slabs.

mod common;

use silo::config::Config;
use silo::decomp::Subdomains;
use silo::state::State;
use silo::step::Simulation;

const STEPS: u64 = 12_000;

fn input() -> Config {
    common::silo_config(
        common::SMALL_SILO,
        300,
        "discharge: {rate_per_min: 6000}\nsum_order: canonical\nseed: 5\n",
    )
}

fn bits(s: &State) -> Vec<[u64; 12]> {
    let p = &s.particles;
    let mut by_id = vec![[0u64; 12]; p.len()];
    for k in 0..p.len() {
        let row = &mut by_id[p.id[k] as usize];
        for (c, v) in [p.pos[k], p.vel[k], p.omega[k], p.force[k]]
            .iter()
            .enumerate()
        {
            for a in 0..3 {
                row[3 * c + a] = v[a].to_bits();
            }
        }
    }
    by_id
}

fn start(cfg: &Config, bed: &State) -> Simulation {
    let mut sim = Simulation::resume(cfg, cfg.scene().unwrap(), bed.clone(), cfg.time.dt);
    sim.enable_discharge(cfg, None).unwrap();
    sim
}

#[test]
fn slabs_with_ghosts_give_the_bits_of_one_simulation() {
    let cfg = input();
    let (packed, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    let bed = packed.snapshot();
    let mut one = start(&cfg, &bed);
    for _ in 0..STEPS {
        one.step().unwrap();
    }
    let (d, _) = one.recirculation.as_ref().unwrap();
    assert!(d.removed >= 10 && d.inserted >= 10, "recirculated");
    let reference = bits(&one.snapshot());
    for (k, margin) in [(1, 1.0), (2, 1.0), (3, 2.0), (4, 1.0)] {
        let mut split = Subdomains::new(&cfg, start(&cfg, &bed), k, margin).unwrap();
        let counts = split.counts();
        if k > 1 {
            assert!(
                counts.iter().all(|&(_, g)| g > 0),
                "K = {k}: every slab has ghosts: {counts:?}"
            );
        }
        let first_owner: Vec<usize> = {
            let s = split.gather();
            s.particles
                .pos
                .iter()
                .map(|x| split.slabs().owner(x))
                .collect()
        };
        for _ in 0..STEPS {
            split.step().unwrap();
        }
        let end = split.gather();
        let changed = end
            .particles
            .pos
            .iter()
            .zip(&first_owner)
            .filter(|(x, &o)| split.slabs().owner(x) != o)
            .count();
        eprintln!(
            "K = {k}: counts at the start {counts:?}, {} redistributions, {changed} particles changed slab",
            split.redistributions
        );
        if k > 1 {
            assert!(changed > 0, "K = {k}: particles must cross slab bounds");
        }
        let got = bits(&end);
        let differing = got.iter().zip(&reference).filter(|(a, b)| a != b).count();
        assert_eq!(
            differing, 0,
            "K = {k}: {differing} particles differ from one simulation"
        );
    }
}

#[test]
fn the_list_order_is_refused() {
    let cfg = common::silo_config(common::SMALL_SILO, 100, "seed: 5\n");
    let (sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    let err = Subdomains::new(&cfg, sim, 2, 1.0).err().expect("refused");
    assert!(err.contains("sum_order"), "{err}");
}
