//! The ranks of a decomposition as MPI processes (feature `mpi`, rsmpi on
//! the system's MPI library).

use super::Transport;
use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Threading;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;
use std::sync::Mutex;

/// MPI_COMM_WORLD as a `Transport`. Every call goes through one lock: MPI
/// is initialised `Threading::Serialized` (`initialize`), which lets any
/// thread call it, one call at a time.
pub struct MpiTransport {
    world: Mutex<World>,
    rank: usize,
    size: usize,
}

/// The communicator and the ghost exchange's flat buffers and counts,
/// kept between steps.
struct World {
    comm: SimpleCommunicator,
    scratch: Scratch,
}

// SAFETY: the handle is MPI_COMM_WORLD's, valid on every thread, and every
// MPI call through it holds the transport's lock, so calls from several
// threads are serialised as `Threading::Serialized` requires.
unsafe impl Send for World {}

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
    /// Over MPI_COMM_WORLD. MPI must be initialised (`initialize`).
    pub fn world() -> Self {
        let comm = SimpleCommunicator::world();
        let (rank, size) = (comm.rank() as usize, comm.size() as usize);
        MpiTransport {
            world: Mutex::new(World {
                comm,
                scratch: Scratch::default(),
            }),
            rank,
            size,
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, World> {
        // A panic inside an MPI call leaves nothing half-written to guard.
        self.world.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Abort the whole job (a rank that cannot go on must not leave the
    /// others waiting in a collective).
    pub fn abort(&self, code: i32) -> ! {
        self.lock().comm.abort(code)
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
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn all_gather(&self, mine: &[f64]) -> Vec<Vec<f64>> {
        let world = &self.lock().comm;
        let k = self.size();
        let mut counts = vec![0 as Count; k];
        world.all_gather_into(&count_of(mine.len()), &mut counts[..]);
        let displs = displacements(&counts);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let mut buf = vec![0.0f64; total];
        {
            let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            world.all_gather_varcount_into(mine, &mut part);
        }
        (0..k)
            .map(|q| buf[displs[q] as usize..(displs[q] + counts[q]) as usize].to_vec())
            .collect()
    }

    fn gather_to_root(&self, mine: &[f64]) -> Option<Vec<Vec<f64>>> {
        let world = &self.lock().comm;
        let root = world.process_at_rank(0);
        let count = count_of(mine.len());
        if self.rank != 0 {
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
        self.lock()
            .comm
            .all_reduce_into(&(flag as i32), &mut out, SystemOperation::max());
        out != 0
    }

    fn exchange_into(&self, send: &[Vec<f64>], recv_words: &[usize], recv: &mut [Vec<f64>]) {
        let k = self.size();
        assert!(
            send.len() == k && recv_words.len() == k && recv.len() == k,
            "one message per rank"
        );
        let mut world = self.lock();
        let World { comm, scratch } = &mut *world;
        let Scratch {
            send: flat_send,
            recv: flat_recv,
            send_counts,
            recv_counts,
            send_displs,
            recv_displs,
        } = scratch;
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
            comm.all_to_all_varcount_into(&out, &mut inp);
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
