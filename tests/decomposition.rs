//! The bed in K slabs with ghosts (`decomp::SlabRun` over
//! `ThreadTransport`: the protocol of the MPI ranks, run as threads of one
//! process) gives the bits of one simulation with `sum_order: canonical`:
//! every particle's position, velocity, spin and force, through removals
//! and reinsertions at 6000/min, for K = 1 to 4, with particles moving
//! between slabs.

mod common;

use silo::config::Config;
use silo::decomp::{Rebalance, SlabRun, ThreadTransport, Transport};
use silo::diagnostics::{measure, Diagnostics};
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
    common::bits_by_id(&s.particles)
}

fn start(cfg: &Config, bed: &State) -> Simulation {
    let mut sim = Simulation::resume(cfg, cfg.scene().unwrap(), bed.clone(), cfg.time.dt);
    sim.enable_discharge(cfg, None).unwrap();
    sim
}

/// The bed `bed` run for STEPS in `k` thread ranks; the whole bed at the
/// end (rank 0's gather), the redistributions (and how many of them for
/// an imbalance), particles that changed rank, and the owned and ghost
/// counts at the start.
type Decomposed = (State, (u64, u64), usize, Vec<(usize, usize)>, Diagnostics);

fn decomposed(
    cfg: &Config,
    bed: &State,
    k: usize,
    margin: f64,
    rebalance: Rebalance,
) -> Decomposed {
    let first = start(cfg, bed);
    let recirculation = first.recirculation.clone();
    let state = first.snapshot();
    let handles: Vec<_> = ThreadTransport::ranks(k)
        .into_iter()
        .map(|t| {
            let (cfg, state, recirculation) = (cfg.clone(), state.clone(), recirculation.clone());
            std::thread::spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut run = SlabRun::new(t, &cfg, state, recirculation, margin).unwrap();
                    run.set_rebalance(rebalance);
                    let counts = run.counts();
                    let me = run.transport().rank();
                    let mine: Vec<u32> = run.sim.particles.id[..run.owned].to_vec();
                    for _ in 0..STEPS {
                        run.step().unwrap();
                    }
                    let end = run.gather();
                    let diagnostics = run.diagnostics();
                    let moved = mine
                        .iter()
                        .filter(|&&id| run.slabs().owner(&end.particles.pos[id as usize]) != me)
                        .count();
                    let rebalances = run.stats.rebalances;
                    (
                        end,
                        (run.redistributions, rebalances),
                        moved,
                        counts,
                        diagnostics,
                    )
                })
            })
        })
        .collect();
    let results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    let moved = results.iter().map(|r| r.2).sum();
    let counts = results.iter().map(|r| r.3).collect();
    let (end, redistributions, _, _, diagnostics) = results.into_iter().next().unwrap();
    (end, redistributions, moved, counts, diagnostics)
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
    let log_row = measure(&one);
    // The last case moves the slab bounds every 40 steps on the measured
    // cost, whatever it is (timing decides where they fall, never the bits).
    let every = Rebalance {
        after_steps: 40,
        imbalance: -1.0,
    };
    let cases = [
        (1, 1.0, Rebalance::default()),
        (2, 1.0, Rebalance::NEVER),
        (3, 2.0, Rebalance::default()),
        (4, 1.0, Rebalance::NEVER),
        (3, 1.0, every),
    ];
    for (k, margin, rebalance) in cases {
        let (end, (redistributions, rebalances), moved, counts, diagnostics) =
            decomposed(&cfg, &bed, k, margin, rebalance);
        eprintln!("K = {k}: owned and ghosts at the start {counts:?}, {redistributions} redistributions ({rebalances} for an imbalance), {moved} particles changed rank");
        if rebalance == every {
            assert!(
                rebalances > STEPS / 40 / 2,
                "K = {k}: {rebalances} rebalances in {STEPS} steps, one due every 40"
            );
        }
        if rebalance == Rebalance::NEVER {
            assert_eq!(rebalances, 0, "K = {k}: no rebalance asked for");
        }
        if k > 1 {
            assert!(
                counts.iter().all(|&(_, g)| g > 0),
                "K = {k}: every rank has ghosts: {counts:?}"
            );
            assert!(moved > 0, "K = {k}: particles must change rank");
        }
        let got = bits(&end);
        let differing = got.iter().zip(&reference).filter(|(a, b)| a != b).count();
        assert_eq!(
            differing, 0,
            "K = {k}: {differing} particles differ from one simulation"
        );
        assert_eq!(
            format!("{diagnostics:?}"),
            format!("{log_row:?}"),
            "K = {k}: the log's scalars differ"
        );
    }
}

#[test]
fn the_list_order_is_refused() {
    let cfg = common::silo_config(common::SMALL_SILO, 100, "seed: 5\n");
    let (sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    let t = ThreadTransport::ranks(1).pop().unwrap();
    let err = SlabRun::new(t, &cfg, sim.snapshot(), None, 1.0)
        .err()
        .expect("refused");
    assert!(err.contains("sum_order"), "{err}");
}

/// `silo pack` on K ranks (here threads speaking the ranks' protocol):
/// every rank places the same cloud, the slabs settle it, and rank 0's bed
/// has the bits of one process packing with `sum_order: canonical`: every
/// sphere, every open contact, the settling time and the statistics.
#[test]
fn a_decomposed_pack_gives_the_bed_of_one_process() {
    let cfg = input();
    let (one, stats) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    let reference = one.snapshot();
    for k in [2, 3] {
        let handles: Vec<_> = ThreadTransport::ranks(k)
            .into_iter()
            .map(|t| {
                let cfg = cfg.clone();
                std::thread::spawn(move || {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .build()
                        .unwrap();
                    pool.install(|| silo::decomp::pack_decomposed(t, &cfg, |_, _, _| {}).unwrap())
                })
            })
            .collect();
        let results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        let rank0 = bits(&results[0].0.snapshot());
        assert!(
            results[1..]
                .iter()
                .all(|(b, _)| bits(&b.snapshot()) == rank0),
            "K = {k}: every rank gets the same bed"
        );
        let (bed, got) = &results[0];
        let end = bed.snapshot();
        assert_eq!(bits(&end), bits(&reference), "K = {k}: the spheres differ");
        assert!(
            end.history == reference.history,
            "K = {k}: the open contacts differ"
        );
        assert!(!end.history.pairs.is_empty(), "a settled bed has contacts");
        assert_eq!(
            (
                got.settle_time.to_bits(),
                got.steps,
                got.bulk_fraction.to_bits()
            ),
            (
                stats.settle_time.to_bits(),
                stats.steps,
                stats.bulk_fraction.to_bits()
            ),
            "K = {k}: the statistics differ"
        );
        assert_eq!(
            got.max_overlap_d.to_bits(),
            stats.max_overlap_d.to_bits(),
            "K = {k}"
        );
    }
}
