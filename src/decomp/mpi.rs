//! The ranks of a decomposition as MPI processes (feature `mpi`, rsmpi on
//! the system's MPI library).

use super::{SlabRun, Transport};
use crate::bench::{check_pool, fresh_copy, time_engine, BenchResult, Plan};
use crate::config::{Config, SumOrder};
use crate::pack::PackStats;
use crate::run::{run_with, RunOptions, RunSummary};
use crate::step::Simulation;
use crate::threads::with_threads;
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Threading;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;
use std::cell::RefCell;
use std::sync::atomic::AtomicBool;

/// MPI_COMM_WORLD as a `Transport`.
pub struct MpiTransport {
    world: SimpleCommunicator,
    /// The ghost exchange's flat buffers and counts, kept between steps.
    scratch: RefCell<Scratch>,
}

/// What one all-to-all of `exchange_into` needs besides the messages.
#[derive(Default)]
struct Scratch {
    send: Vec<f64>,
    recv: Vec<f64>,
    send_counts: Vec<Count>,
    recv_counts: Vec<Count>,
    send_displs: Vec<Count>,
    recv_displs: Vec<Count>,
}

impl MpiTransport {
    /// Over MPI_COMM_WORLD. MPI must be initialised, for calls from any one
    /// thread at a time (`Threading::Serialized`): the step loop runs on a
    /// pool thread.
    pub fn world() -> Self {
        MpiTransport {
            world: SimpleCommunicator::world(),
            scratch: RefCell::new(Scratch::default()),
        }
    }

    /// Abort the whole job (a rank that cannot go on must not leave the
    /// others waiting in a collective).
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }
}

fn displacements(counts: &[Count]) -> Vec<Count> {
    let mut displs = Vec::with_capacity(counts.len());
    displacements_into(counts, &mut displs);
    displs
}

/// Each count's offset in the flat buffer, into `displs` (reused).
fn displacements_into(counts: &[Count], displs: &mut Vec<Count>) {
    displs.clear();
    displs.extend(counts.iter().scan(0, |at, &c| {
        let d = *at;
        *at += c;
        Some(d)
    }));
}

fn count_of(len: usize) -> Count {
    Count::try_from(len).expect("a message of fewer than 2^31 words")
}

impl Transport for MpiTransport {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn all_gather(&self, mine: &[f64]) -> Vec<Vec<f64>> {
        let k = self.size();
        let mut counts = vec![0 as Count; k];
        self.world
            .all_gather_into(&count_of(mine.len()), &mut counts[..]);
        let displs = displacements(&counts);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let mut buf = vec![0.0f64; total];
        {
            let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(mine, &mut part);
        }
        (0..k)
            .map(|q| buf[displs[q] as usize..(displs[q] + counts[q]) as usize].to_vec())
            .collect()
    }

    fn gather_to_root(&self, mine: &[f64]) -> Option<Vec<Vec<f64>>> {
        let root = self.world.process_at_rank(0);
        let count = count_of(mine.len());
        if self.world.rank() != 0 {
            root.gather_into(&count);
            root.gather_varcount_into(mine);
            return None;
        }
        let k = self.size();
        let mut counts = vec![0 as Count; k];
        root.gather_into_root(&count, &mut counts[..]);
        let displs = displacements(&counts);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let mut buf = vec![0.0f64; total];
        {
            let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            root.gather_varcount_into_root(mine, &mut part);
        }
        Some(
            (0..k)
                .map(|q| buf[displs[q] as usize..(displs[q] + counts[q]) as usize].to_vec())
                .collect(),
        )
    }

    fn any(&self, flag: bool) -> bool {
        let mut out = 0i32;
        self.world
            .all_reduce_into(&(flag as i32), &mut out, SystemOperation::max());
        out != 0
    }

    fn exchange_into(&self, send: &[Vec<f64>], recv_words: &[usize], recv: &mut [Vec<f64>]) {
        let k = self.size();
        assert!(
            send.len() == k && recv_words.len() == k && recv.len() == k,
            "one message per rank"
        );
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            send: flat_send,
            recv: flat_recv,
            send_counts,
            recv_counts,
            send_displs,
            recv_displs,
        } = &mut *scratch;
        send_counts.clear();
        send_counts.extend(send.iter().map(|m| count_of(m.len())));
        recv_counts.clear();
        recv_counts.extend(recv_words.iter().map(|&n| count_of(n)));
        displacements_into(send_counts, send_displs);
        displacements_into(recv_counts, recv_displs);
        flat_send.clear();
        for m in send {
            flat_send.extend_from_slice(m);
        }
        flat_recv.clear();
        flat_recv.resize(recv_words.iter().sum(), 0.0);
        {
            let out = Partition::new(&flat_send[..], &send_counts[..], &send_displs[..]);
            let mut inp = PartitionMut::new(&mut flat_recv[..], &recv_counts[..], &recv_displs[..]);
            self.world.all_to_all_varcount_into(&out, &mut inp);
        }
        for (q, r) in recv.iter_mut().enumerate() {
            let at = recv_displs[q] as usize;
            r.clear();
            r.extend_from_slice(&flat_recv[at..at + recv_words[q]]);
        }
    }
}

/// MPI, initialised for this process; finalised when dropped.
pub struct Mpi {
    _universe: mpi::environment::Universe,
    /// This process's rank and the rank count of MPI_COMM_WORLD.
    pub rank: usize,
    pub size: usize,
}

/// Initialise MPI for silo's threads: the step loop calls MPI from a rayon
/// pool thread, one call at a time, which needs `MPI_THREAD_SERIALIZED`.
pub fn initialize() -> Result<Mpi, String> {
    let (universe, level) = mpi::initialize_with_threading(Threading::Serialized)
        .ok_or("MPI was already initialised in this process")?;
    if level < Threading::Serialized {
        return Err(format!(
            "the MPI library offers thread level {level:?}; silo calls MPI from a pool thread and needs Serialized (rebuild Open MPI or MPICH with thread support)"
        ));
    }
    let world = universe.world();
    Ok(Mpi {
        rank: world.rank() as usize,
        size: world.size() as usize,
        _universe: universe,
    })
}

/// `silo run` on the ranks of MPI_COMM_WORLD: the bed in slabs, rank 0
/// writing the files. The force sums run in the order `--sum-order` asks
/// for, by default the canonical one (ranks need it to give one process's
/// bits), and the checkpoint records it.
pub fn run_on_ranks(
    opts: &RunOptions,
    stop: &AtomicBool,
    progress: impl FnMut(f64, f64, f64),
) -> Result<RunSummary, String> {
    run_with(opts, stop, progress, |cfg, mut sim, layout| {
        let transport = MpiTransport::world();
        let k = transport.size();
        let mut cfg = cfg.clone();
        // A list-order run of ranks goes on in its order; anything else
        // in the canonical one unless `--sum-order` says otherwise.
        let order = opts.sum_order.unwrap_or(if layout.is_some() {
            SumOrder::List
        } else {
            SumOrder::Canonical
        });
        if cfg.sum_order != order && transport.rank() == 0 {
            eprintln!(
                "silo: note: the stored input sums forces in list order; on {k} ranks they are summed in the canonical order from step {} on (sum_order: canonical, docs/input.md), which the checkpoint records; `--sum-order list` is faster and matches only runs on {k} ranks",
                sim.step,
            );
        }
        cfg.sum_order = order;
        let recirculation = sim.recirculation.take();
        let had_layout = layout.is_some();
        let (run, why) = SlabRun::resumed(
            transport,
            &cfg,
            sim.snapshot(),
            recirculation,
            super::MARGIN_SKINS,
            layout,
        )?;
        if run.transport().rank() == 0 {
            match why {
                Some(why) => eprintln!(
                    "silo: note: the bed is split afresh ({why}): a list-order run continues bit for bit only on the ranks that wrote it"
                ),
                None if order == SumOrder::List && !had_layout => eprintln!(
                    "silo: note: the forces are summed in the list order on {k} ranks: the bits are those of {k} ranks only (threads and other rank counts give others); restarts on {k} ranks continue them"
                ),
                None => {}
            }
        }
        Ok(run)
    })
}

/// `silo pack` on the ranks of MPI_COMM_WORLD (`super::pack_decomposed`),
/// in the canonical order whatever the input says; every rank gets the
/// bed and its statistics, with the input it was packed with.
pub fn pack_on_ranks(
    cfg: &Config,
    progress: impl FnMut(f64, f64, f64),
) -> Result<(Config, Simulation, PackStats), String> {
    let transport = MpiTransport::world();
    let mut cfg = cfg.clone();
    if cfg.sum_order != SumOrder::Canonical && transport.rank() == 0 {
        eprintln!(
            "silo: note: on {} ranks the forces are summed in the canonical order (sum_order: canonical, docs/input.md), which the checkpoint records; `silo pack` on threads gives the same bed with that input",
            transport.size()
        );
    }
    cfg.sum_order = SumOrder::Canonical;
    let (bed, stats) = super::pack_decomposed(transport, &cfg, progress)?;
    Ok((cfg, bed, stats))
}

/// `silo bench` on the ranks of MPI_COMM_WORLD, `threads` threads each:
/// the bed in slabs, timed as production runs it, in the input's order of
/// the sums.
pub fn bench_on_ranks(
    cfg: &Config,
    bed: &Simulation,
    threads: usize,
    plan: Plan,
) -> Result<BenchResult, String> {
    with_threads(threads, || {
        check_pool(threads)?;
        let mut sim = fresh_copy(cfg, bed, threads)?;
        let recirculation = sim.recirculation.take();
        let mut run = SlabRun::new(
            MpiTransport::world(),
            cfg,
            sim.snapshot(),
            recirculation,
            super::MARGIN_SKINS,
        )?;
        time_engine(&mut run, cfg, threads, plan)
    })
}
