//! The step-loop benchmark: particle-steps per second on a settled bed, for
//! several thread counts, with the time split by stage. Settling happens
//! before and outside the timed region.

use crate::config::Config;
use crate::step::{Phase, Simulation, StageTimers};
use crate::threads::with_threads;
use std::time::Instant;

/// One thread count's result.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchResult {
    pub threads: usize,
    /// Median particle-steps per second over the repeats.
    pub median: f64,
    /// Every repeat's particle-steps per second.
    pub samples: Vec<f64>,
    /// Stage times summed over all repeats, s.
    pub split: StageTimers,
    /// Wall time of all repeats, s (the stages plus what no stage times).
    pub wall: std::time::Duration,
    /// Neighbour rebuilds over all repeats.
    pub rebuilds: u64,
    pub steps: u64,
    pub particles: usize,
    /// On ranks: what the decomposition did (`decomp::Decomposition::report`).
    pub decomposition: Option<String>,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        0.0
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// What one timing runs: `repeats` timed runs of `steps` steps each, after
/// `warmup` untimed steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Plan {
    pub warmup: u64,
    pub steps: u64,
    pub repeats: usize,
}

/// Time `plan` from a copy of `bed` on a pool of `threads` threads, with
/// recirculation at the input's rate when it is above zero. Errors, naming
/// the stage, when the pool or recirculation cannot start or the bed goes
/// unstable: a timing of a broken run would look like a slow one.
pub fn try_time_steps(
    cfg: &Config,
    bed: &Simulation,
    threads: usize,
    plan: Plan,
) -> Result<BenchResult, String> {
    time_copy(cfg, bed, threads, plan, |_| Ok(()))
}

/// `plan` timed on a copy of `bed` on `threads` threads, after `prepare`
/// has had the copy (on ranks, it decomposes it).
fn time_copy(
    cfg: &Config,
    bed: &Simulation,
    threads: usize,
    plan: Plan,
    prepare: impl FnOnce(&mut Simulation) -> Result<(), String> + Send,
) -> Result<BenchResult, String> {
    with_threads(threads, || {
        check_pool(threads)?;
        let mut sim = fresh_copy(cfg, bed, threads)?;
        prepare(&mut sim)?;
        time_steps_of(&mut sim, cfg, threads, plan)
    })
}

/// `try_time_steps` on the ranks of MPI_COMM_WORLD, `threads` threads
/// each: the bed in slabs, timed as production runs it, in the input's
/// order of the sums.
#[cfg(feature = "mpi")]
pub fn time_steps_on_ranks(
    cfg: &Config,
    bed: &Simulation,
    threads: usize,
    plan: Plan,
) -> Result<BenchResult, String> {
    use crate::decomp::{mpi::MpiTransport, MARGIN_SKINS};
    time_copy(cfg, bed, threads, plan, |sim| {
        sim.decompose(Box::new(MpiTransport::world()), MARGIN_SKINS, None)
            .map(|_| ())
    })
}

/// `with_threads` falls back to the global pool when it cannot start one;
/// a timing under another thread count would be mislabelled.
pub fn check_pool(threads: usize) -> Result<(), String> {
    if threads > 0 && rayon::current_num_threads() != threads {
        return Err(format!(
            "bench: cannot start a pool of {threads} threads (running on {})",
            rayon::current_num_threads()
        ));
    }
    Ok(())
}

/// The bed to time: `bed` resumed, with recirculation at the input's rate.
pub fn fresh_copy(cfg: &Config, bed: &Simulation, threads: usize) -> Result<Simulation, String> {
    let mut sim = Simulation::resume(cfg, Phase::Production, bed.scene().clone(), bed.snapshot());
    if cfg.discharge.rate_per_min > 0.0 {
        sim.enable_discharge(cfg, None).map_err(|e| {
            format!("bench on {threads} thread(s): cannot start recirculation: {e}")
        })?;
    }
    Ok(sim)
}

/// Time `plan` on `sim` (on threads, or this rank's slab: then every rank
/// times the same steps, collectively).
pub fn time_steps_of(
    sim: &mut Simulation,
    cfg: &Config,
    threads: usize,
    plan: Plan,
) -> Result<BenchResult, String> {
    let Plan {
        warmup,
        steps,
        repeats,
    } = plan;
    // Slot forces on production's output cadence.
    sim.record_every = crate::run::record_cadence(cfg);
    sim.advance(warmup).map_err(|e| {
        format!("bench on {threads} thread(s): unstable in the {warmup} warm-up steps: {e}")
    })?;
    let (t0, r0) = (sim.timers, sim.counters().rebuilds);
    let mut samples = Vec::with_capacity(repeats);
    let mut wall = std::time::Duration::ZERO;
    let n = sim.bed_len();
    for k in 0..repeats {
        let start = Instant::now();
        // A bed that goes unstable here fails the same way in production.
        sim.advance(steps).map_err(|e| {
            format!(
                "bench on {threads} thread(s): unstable in timed repeat {} of {repeats}: {e}",
                k + 1
            )
        })?;
        let took = start.elapsed();
        wall += took;
        samples.push(n as f64 * steps as f64 / took.as_secs_f64());
    }
    Ok(BenchResult {
        threads,
        median: median(&samples),
        samples,
        split: sim.timers.since(&t0),
        wall,
        rebuilds: sim.counters().rebuilds - r0,
        steps: steps * repeats as u64,
        particles: n,
        decomposition: sim.decomposition_report(),
    })
}

/// A stored bed to time under the bench's own input `cfg` (its rate and
/// step), not the input it was stored with: only its particles and springs
/// are taken, so the stored input must describe the same bed (the same
/// geometry and particles); another scene's bed used to be timed in this
/// one's walls.
pub fn bed_of(cfg: &Config, path: &std::path::Path) -> Result<Simulation, String> {
    let ck = crate::io::read_checkpoint(path).map_err(|e| e.to_string())?;
    if ck.settling.is_some() {
        return Err(format!(
            "--bed {}: a pack still settling (not at rest): finish it with `silo pack --resume`",
            path.display()
        ));
    }
    let stored = Config::from_yaml(&ck.config_yaml)
        .map_err(|e| format!("--bed {}: stored input: {e}", path.display()))?;
    let (a, b) = (&stored.particles, &cfg.particles);
    let differs = if stored.geometry != cfg.geometry {
        Some("geometry")
    } else if a.count != b.count {
        Some("particles.count")
    } else if a.diameter != b.diameter {
        Some("particles.diameter")
    } else {
        None
    };
    if let Some(field) = differs {
        return Err(format!(
            "--bed {}: this bed was packed for another scene ({field} differs from the bench input's); pack a bed of this input, or leave --bed out",
            path.display()
        ));
    }
    let scene = cfg.scene().map_err(|e| e.to_string())?;
    Ok(Simulation::resume(cfg, Phase::Production, scene, ck.state))
}

/// The bench's table, in the order it prints: what is timed, how to read
/// it, the column heads. `ranks` is the job's rank count.
pub fn table_heading(cfg: &Config, bed: &Simulation, plan: Plan, ranks: usize) -> [String; 3] {
    let Plan {
        warmup,
        steps,
        repeats,
    } = plan;
    [
        format!(
            "\n{}{} particles, dt = {:e} s, recirculation {} /min, {steps} steps x {repeats} repeats after {warmup} warm-up steps, {} pair kernel, sums in {} order",
            if ranks > 1 {
                format!("{ranks} MPI ranks, threads per rank below; ")
            } else {
                String::new()
            },
            bed.particles.len(),
            bed.dt(),
            cfg.discharge.rate_per_min,
            crate::forces::Kernel::detect().name(),
            cfg.sum_order.name()
        ),
        "percent of the timed wall time; pairs and walls are their tasks' time per thread inside the force phase, whose rest is waiting".to_string(),
        format!(
            "{:>7} {:>14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
            "threads",
            "p-steps/s",
            "forces %",
            "pairs %",
            "walls %",
            "sums %",
            "integr %",
            "neigh %",
            "recirc %",
            "other %",
            "rebuilds"
        ),
    ]
}

/// The table's lines for one thread count: its row, what the
/// decomposition did (on ranks), and its speed-up over `first` (the first
/// count and its median), when it is not the first.
pub fn table_rows(r: &BenchResult, first: (usize, f64)) -> Vec<String> {
    let s = r.split.shares(r.wall, std::time::Duration::ZERO);
    let mut out = vec![format!(
        "{:>7} {:>14.4e} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9}",
        r.threads,
        r.median,
        s.forces,
        s.pairs,
        s.walls,
        s.sums,
        s.integrate,
        s.neighbor,
        s.discharge,
        s.other,
        r.rebuilds
    )];
    if let Some(d) = &r.decomposition {
        out.push(format!("        decomposition: {d}"));
    }
    if r.threads != first.0 {
        out.push(format!(
            "        speed-up over {} thread(s): {:.2}x",
            first.0,
            r.median / first.1
        ));
    }
    out
}
