//! What the ranks of a decomposition say to each other, and one way of
//! saying it without MPI: ranks as threads of one process.

use std::sync::{Arc, Barrier, Mutex};

/// The collective operations a `Decomposition` needs. Every rank calls each one,
/// in the same order.
pub trait Transport {
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// Every rank's words, in rank order, on every rank.
    fn all_gather(&self, mine: &[f64]) -> Vec<Vec<f64>>;
    /// `send[q]` goes to rank q, which expects `recv_words[q]` words from
    /// this one: `recv[q]` is cleared and filled with what rank q sent,
    /// keeping its capacity, so that a step loop that reuses the buffers
    /// allocates nothing once they have grown (on MPI; the thread
    /// transport of the tests allocates).
    fn exchange_into(&self, send: &[Vec<f64>], recv_words: &[usize], recv: &mut [Vec<f64>]);
    /// Every rank's words, in rank order, on rank 0 (`None` elsewhere).
    fn gather_to_root(&self, mine: &[f64]) -> Option<Vec<Vec<f64>>> {
        let all = self.all_gather(mine);
        (self.rank() == 0).then_some(all)
    }
    /// Is the flag set on any rank?
    fn any(&self, flag: bool) -> bool {
        self.all_gather(&[flag as u8 as f64])
            .iter()
            .any(|w| w[0] != 0.0)
    }
}

/// Mailboxes of the thread ranks: `boxes[from][to]`.
struct Mail {
    boxes: Mutex<Vec<Vec<Vec<f64>>>>,
    barrier: Barrier,
}

/// One rank of K threads sharing mailboxes (tests and single-node checks
/// of the protocol; MPI ranks use `decomp::mpi`).
#[derive(Clone)]
pub struct ThreadTransport {
    rank: usize,
    size: usize,
    mail: Arc<Mail>,
}

impl ThreadTransport {
    /// The K ranks, one per thread to be.
    pub fn ranks(k: usize) -> Vec<ThreadTransport> {
        let mail = Arc::new(Mail {
            boxes: Mutex::new(vec![vec![Vec::new(); k]; k]),
            barrier: Barrier::new(k),
        });
        (0..k)
            .map(|rank| ThreadTransport {
                rank,
                size: k,
                mail: mail.clone(),
            })
            .collect()
    }

    fn post_and_collect(&self, send: &[Vec<f64>]) -> Vec<Vec<f64>> {
        {
            let mut b = self.mail.boxes.lock().expect("mailboxes");
            b[self.rank].clone_from_slice(send);
        }
        self.mail.barrier.wait();
        let got = {
            let b = self.mail.boxes.lock().expect("mailboxes");
            (0..self.size).map(|q| b[q][self.rank].clone()).collect()
        };
        // Nobody posts again before everyone has read.
        self.mail.barrier.wait();
        got
    }
}

impl Transport for ThreadTransport {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn all_gather(&self, mine: &[f64]) -> Vec<Vec<f64>> {
        let send = vec![mine.to_vec(); self.size];
        self.post_and_collect(&send)
    }

    fn exchange_into(&self, send: &[Vec<f64>], recv_words: &[usize], recv: &mut [Vec<f64>]) {
        assert!(
            send.len() == self.size && recv_words.len() == self.size && recv.len() == self.size,
            "one message per rank"
        );
        let got = self.post_and_collect(send);
        for ((r, g), &n) in recv.iter_mut().zip(got).zip(recv_words) {
            assert_eq!(g.len(), n, "words from a rank");
            r.clear();
            r.extend_from_slice(&g);
        }
    }
}
