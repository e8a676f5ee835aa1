//! Fast particles (moved more than half the skin since the list was built)
//! are searched each step instead of rebuilding the list: no contact is ever
//! missed, and a restart with extra slots open continues bit for bit.

mod common;

use silo::io::{read_checkpoint, write_checkpoint};
use silo::math::Vec3;
use silo::pack::pack;
use silo::restart::{checkpoint_of, resume};
use silo::step::Simulation;

/// The small silo discharging fast: reinserted spheres fall onto the bed.
fn discharging_bed() -> (silo::config::Config, Simulation) {
    let cfg = common::silo_config(
        common::SMALL_SILO,
        400,
        "seed: 3\ndischarge: {rate_per_min: 6000}\n",
    );
    let (mut sim, _) = pack(&cfg, |_, _, _| {}).unwrap();
    sim.enable_discharge(&cfg, None).unwrap();
    (cfg, sim)
}

/// Every touching pair and wall contact (brute force over all pairs and
/// features) has a slot, listed or extra. Returns the number of extra slots.
fn assert_no_contact_missed(sim: &Simulation) -> usize {
    let p = &sim.particles.pos;
    let r = sim.kind().radius;
    let lists = &sim.lists;
    let extra = lists.extra_pairs();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            if (p[j] - p[i]).norm_squared() < 4.0 * r * r {
                let (a, b) = (i as u32, j as u32);
                assert!(
                    lists.is_listed(a, b) || extra.iter().any(|s| s.i == a && s.j == b),
                    "step {}: touching pair ({i}, {j}) has no slot",
                    sim.steps_taken()
                );
            }
        }
    }
    for (k, x) in p.iter().enumerate() {
        for (f, &feature) in sim.scene().features.iter().enumerate() {
            if sim.scene().touch(feature, x, r).is_some() {
                let row = lists.wall_start[k] as usize..lists.wall_start[k + 1] as usize;
                let has = lists.walls[row].iter().any(|s| s.feature == f as u32)
                    || lists
                        .extra_walls()
                        .iter()
                        .any(|s| s.i == k as u32 && s.feature == f as u32);
                assert!(
                    has,
                    "step {}: particle {k} touches wall feature {f} without a slot",
                    sim.steps_taken()
                );
            }
        }
    }
    extra.len() + lists.extra_walls().len()
}

#[test]
fn no_contact_is_missed_while_reinserted_spheres_fall() {
    let (_, mut sim) = discharging_bed();
    let (mut with_extras, mut extra_slots) = (0, 0);
    let builds = sim.rebuilds();
    let removed = sim.recirculation.as_ref().unwrap().0.removed;
    for _ in 0..6000 {
        sim.advance(1).unwrap();
        let n = assert_no_contact_missed(&sim);
        if n > 0 {
            with_extras += 1;
            extra_slots += n;
        }
    }
    let removed = sim.recirculation.as_ref().unwrap().0.removed - removed;
    eprintln!(
        "{removed} removals, {} rebuilds, {} fast particle-steps, extra slots in {with_extras} of 6000 steps ({extra_slots} in all)",
        sim.rebuilds() - builds,
        sim.fast_particle_steps()
    );
    assert!(removed >= 5, "spheres were reinserted ({removed})");
    assert!(
        with_extras > 100,
        "the fast search found contacts in {with_extras} steps"
    );
}

#[test]
fn a_restart_with_extra_slots_open_continues_bit_for_bit() {
    let (cfg, mut sim) = discharging_bed();
    // Run until contacts live in extra slots, then store the state.
    let mut tries = 0;
    while !(sim.lists.has_extras()
        && sim
            .lists
            .extra_pairs()
            .iter()
            .any(|s| s.spring != Vec3::zeros()))
    {
        sim.advance(1).unwrap();
        tries += 1;
        assert!(
            tries < 20000,
            "no extra contact with a spring in 20000 steps"
        );
    }
    let dir = std::env::temp_dir().join(format!("silo-fast-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.h5");
    write_checkpoint(&path, &checkpoint_of(&cfg, &sim)).unwrap();
    let removed = sim.recirculation.as_ref().unwrap().0.removed;
    let (_, mut resumed) = resume(read_checkpoint(&path).unwrap(), None, None).unwrap();
    assert_eq!(resumed.lists.extra_pairs(), sim.lists.extra_pairs());
    assert_eq!(resumed.lists.extra_walls(), sim.lists.extra_walls());
    sim.advance(3000).unwrap();
    resumed.advance(3000).unwrap();
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(sim.particles.id, resumed.particles.id);
    assert_eq!(
        bits(&sim.particles.pos),
        bits(&resumed.particles.pos),
        "positions"
    );
    assert_eq!(
        bits(&sim.particles.vel),
        bits(&resumed.particles.vel),
        "velocities"
    );
    assert_eq!(
        bits(&sim.particles.omega),
        bits(&resumed.particles.omega),
        "spins"
    );
    assert_eq!(
        sim.snapshot().history,
        resumed.snapshot().history,
        "springs"
    );
    assert_eq!(sim.rebuilds(), resumed.rebuilds());
    assert!(
        sim.recirculation.as_ref().unwrap().0.removed > removed,
        "the continuation includes removals"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `advance(n)` fuses each step's sums with the next step's first half kick
/// and drift; through rebuilds, reinsertions and extra slots it must give
/// the bits of the same number of `advance(1)` calls.
#[test]
fn fused_steps_match_single_steps_bit_for_bit() {
    let (_, mut single) = discharging_bed();
    let (_, mut fused) = discharging_bed();
    let (builds, removed) = (
        single.rebuilds(),
        single.recirculation.as_ref().unwrap().0.removed,
    );
    let mut with_extras = 0;
    for _ in 0..3000 {
        single.advance(1).unwrap();
        with_extras += single.lists.has_extras() as u32;
    }
    // Batches of several lengths, so that batch ends fall anywhere.
    let mut left = 3000u64;
    for n in [1u64, 2, 7, 100, 333].iter().cycle() {
        let n = (*n).min(left);
        fused.advance(n).unwrap();
        left -= n;
        if left == 0 {
            break;
        }
    }
    eprintln!(
        "{} rebuilds, {with_extras} steps with extra slots",
        single.rebuilds() - builds
    );
    assert!(
        single.recirculation.as_ref().unwrap().0.removed > removed,
        "the stretch reinserts spheres"
    );
    assert!(with_extras > 50, "extra slots in {with_extras} steps");
    assert_eq!(
        single.snapshot(),
        fused.snapshot(),
        "state after 3000 steps"
    );
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|x| x.iter().map(|c| c.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&single.particles.pos), bits(&fused.particles.pos));
    assert_eq!(bits(&single.particles.vel), bits(&fused.particles.vel));
    assert_eq!(bits(&single.particles.omega), bits(&fused.particles.omega));
    assert_eq!(bits(&single.particles.force), bits(&fused.particles.force));
    assert_eq!(
        bits(&single.particles.torque),
        bits(&fused.particles.torque)
    );
}
