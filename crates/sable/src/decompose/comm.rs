//! How the processes of a distributed run talk: the [`Comm`] trait (point-to-point exchanges with known
//! partners, gathers), its reductions, and [`ThreadComm`], ranks that are threads of one process (for
//! tests and for checking a decomposition without MPI). The MPI implementation is in the `sable` command,
//! behind its `mpi` feature.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex};

/// The communication a distributed run needs. Every rank calls the same methods in the same order
/// (collective calls); between two ranks, messages arrive in the order they were sent.
pub trait Comm {
    /// This process's rank, 0..size.
    fn rank(&self) -> usize;
    /// The number of ranks.
    fn size(&self) -> usize;
    /// Sends each `(rank, bytes)` of `to` and returns one message from each rank of `from`, in the order
    /// of `from`. Partners must agree: rank a lists b in `from` exactly when b sends to a.
    fn exchange(&mut self, to: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>>;
    /// Every rank's `bytes`, in rank order, on every rank.
    fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
        let n = self.size();
        let to = (0..n).map(|r| (r, bytes.clone())).collect();
        let from: Vec<usize> = (0..n).collect();
        self.exchange(to, &from)
    }
    /// Every rank's `bytes`, in rank order, on rank 0 (`None` on the others).
    fn gather(&mut self, bytes: Vec<u8>) -> Option<Vec<Vec<u8>>> {
        if self.rank() == 0 {
            let from: Vec<usize> = (0..self.size()).collect();
            Some(self.exchange(vec![(0, bytes)], &from))
        } else {
            self.exchange(vec![(0, bytes)], &[]);
            None
        }
    }
}

impl<C: Comm + ?Sized> Comm for Box<C> {
    fn rank(&self) -> usize {
        (**self).rank()
    }

    fn size(&self) -> usize {
        (**self).size()
    }

    fn exchange(&mut self, to: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>> {
        (**self).exchange(to, from)
    }

    fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
        (**self).all_gather(bytes)
    }

    fn gather(&mut self, bytes: Vec<u8>) -> Option<Vec<Vec<u8>>> {
        (**self).gather(bytes)
    }
}

/// Whether any rank's `flag` is true (the same answer on every rank).
pub fn any(comm: &mut dyn Comm, flag: bool) -> bool {
    comm.all_gather(vec![u8::from(flag)]).iter().any(|b| b.first() == Some(&1))
}

/// The sums over the ranks of `values` (each rank passes as many), added in rank order: the same bits
/// on every rank and in every run with the same number of ranks.
pub fn sum(comm: &mut dyn Comm, values: &[f64]) -> Vec<f64> {
    let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut total = vec![0.0; values.len()];
    for b in comm.all_gather(bytes) {
        for (t, c) in total.iter_mut().zip(b.chunks_exact(8)) {
            *t += f64::from_le_bytes(c.try_into().expect("8 bytes"));
        }
    }
    total
}

/// The largest over the ranks of each of `values` (each rank passes as many): the same on every rank.
pub fn max(comm: &mut dyn Comm, values: &[f64]) -> Vec<f64> {
    let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let mut most = vec![f64::NEG_INFINITY; values.len()];
    for b in comm.all_gather(bytes) {
        for (m, c) in most.iter_mut().zip(b.chunks_exact(8)) {
            *m = m.max(f64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
    }
    most
}

/// Ranks that are threads of one process: [`ThreadComm::group`] makes one handle per rank, each to be
/// moved to its own thread. Messages are queued per (sender, receiver).
#[derive(Debug)]
pub struct ThreadComm {
    rank: usize,
    size: usize,
    boxes: Arc<Mailboxes>,
}

#[derive(Debug)]
struct Mailboxes {
    /// Queue of sender s to receiver r at `s * size + r`.
    queues: Mutex<Vec<VecDeque<Vec<u8>>>>,
    arrived: Condvar,
}

impl ThreadComm {
    /// One handle for each of `size` ranks (at least one).
    pub fn group(size: usize) -> Vec<ThreadComm> {
        let size = size.max(1);
        let boxes =
            Arc::new(Mailboxes { queues: Mutex::new(vec![VecDeque::new(); size * size]), arrived: Condvar::new() });
        (0..size).map(|rank| ThreadComm { rank, size, boxes: boxes.clone() }).collect()
    }
}

impl Comm for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn exchange(&mut self, to: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>> {
        let mut q = self.boxes.queues.lock().expect("no rank panicked while holding the mailboxes");
        for (r, bytes) in to {
            q[self.rank * self.size + r].push_back(bytes);
        }
        self.boxes.arrived.notify_all();
        let mut got = Vec::with_capacity(from.len());
        for &s in from {
            loop {
                if let Some(m) = q[s * self.size + self.rank].pop_front() {
                    got.push(m);
                    break;
                }
                q = self.boxes.arrived.wait(q).expect("no rank panicked while holding the mailboxes");
            }
        }
        got
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_exchange_in_order_and_reduce_in_rank_order() {
        let handles: Vec<_> = ThreadComm::group(3)
            .into_iter()
            .map(|mut c| {
                std::thread::spawn(move || {
                    let r = c.rank();
                    // A ring: each sends two messages to the next and receives the previous one's.
                    let next = (r + 1) % 3;
                    let prev = (r + 2) % 3;
                    let got = c.exchange(vec![(next, vec![r as u8, 1]), (next, vec![r as u8, 2])], &[prev, prev]);
                    assert_eq!(got, vec![vec![prev as u8, 1], vec![prev as u8, 2]]);
                    let s = sum(&mut c, &[0.1 * (r as f64 + 1.0), 1.0]);
                    let flag = any(&mut c, r == 2);
                    assert_eq!(max(&mut c, &[r as f64, -(r as f64)]), vec![2.0, 0.0]);
                    let gathered = c.gather(vec![r as u8]);
                    (r, s, flag, gathered)
                })
            })
            .collect();
        for h in handles {
            let (r, s, flag, gathered) = h.join().expect("rank thread");
            // (0.1 + 0.2) + 0.3 in that order on every rank.
            assert_eq!(s, vec![0.1 + 0.2 + 0.30000000000000004, 3.0]);
            assert!(flag);
            assert_eq!(gathered, (r == 0).then(|| vec![vec![0], vec![1], vec![2]]));
        }
    }
}
