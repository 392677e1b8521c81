//! The processes a run is shared among: one, or the ranks of an MPI job (feature `mpi`), as a
//! [`sable::decompose::Comm`].

use sable::decompose::Comm;

/// Keeps MPI initialised while it lives (finalised when dropped); nothing without the `mpi` feature.
pub struct Session {
    #[cfg(feature = "mpi")]
    _universe: Option<mpi::environment::Universe>,
}

/// Starts MPI for the commands that may run distributed (`run`, `bench`, `scaling`), when built with
/// the `mpi` feature.
pub fn start(distributed: bool) -> Session {
    #[cfg(feature = "mpi")]
    {
        let universe =
            distributed.then(|| mpi::initialize_with_threading(mpi::Threading::Funneled)).flatten().map(|(u, _)| u);
        if universe.is_some() {
            abort_on_panic();
        }
        Session { _universe: universe }
    }
    #[cfg(not(feature = "mpi"))]
    {
        let _ = distributed;
        Session {}
    }
}

/// Makes a panic on any rank end the whole job (after the usual message): unwinding would finalise MPI,
/// which waits for the other ranks, themselves waiting for this one in the next exchange, and `mpirun`
/// would never exit.
#[cfg(feature = "mpi")]
fn abort_on_panic() {
    let report = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        report(info);
        abort(101);
    }));
}

/// The ranks of the MPI job this process is part of, when there are more than one; `None` in a single
/// process (or without the `mpi` feature).
pub fn world() -> Option<Box<dyn Comm>> {
    #[cfg(feature = "mpi")]
    {
        if !mpi::environment::is_initialized() {
            return None;
        }
        let comm = mpi_comm::MpiComm::world();
        (comm.size() > 1).then(|| Box::new(comm) as Box<dyn Comm>)
    }
    #[cfg(not(feature = "mpi"))]
    None
}

/// This process's rank and the number of ranks ((0, 1) in a single process).
pub fn rank_and_size() -> (usize, usize) {
    world().map_or((0, 1), |c| (c.rank(), c.size()))
}

/// Waits until every rank of the job gets here (nothing in a single process).
pub fn barrier() {
    if let Some(mut c) = world() {
        c.all_gather(Vec::new());
    }
}

/// Ends every rank of the job with `code` (after this one printed why): an error only this rank saw
/// (an output it could not write) would otherwise leave the others waiting for it.
pub fn abort(code: i32) {
    #[cfg(feature = "mpi")]
    if mpi::environment::is_initialized() {
        use mpi::topology::Communicator;
        mpi::topology::SimpleCommunicator::world().abort(code);
    }
    let _ = code;
}

#[cfg(feature = "mpi")]
mod mpi_comm {
    use mpi::Count;
    use mpi::datatype::PartitionMut;
    use mpi::topology::SimpleCommunicator;
    use mpi::traits::*;
    use sable::decompose::Comm;

    /// The world communicator of an MPI job.
    pub struct MpiComm {
        world: SimpleCommunicator,
    }

    impl MpiComm {
        pub fn world() -> Self {
            MpiComm { world: SimpleCommunicator::world() }
        }
    }

    /// Offsets of consecutive blocks of these sizes.
    fn displacements(counts: &[Count]) -> Vec<Count> {
        counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect()
    }

    /// `buf` cut into blocks of `counts` bytes, each without its first byte (see [`framed`]).
    fn split(buf: &[u8], counts: &[Count]) -> Vec<Vec<u8>> {
        let mut at = 0;
        counts
            .iter()
            .map(|&c| {
                let b = buf[at + 1..at + c as usize].to_vec();
                at += c as usize;
                b
            })
            .collect()
    }

    /// `bytes` after one byte: no buffer handed to a collective is ever empty (two empty buffers share
    /// one dangling address, which OpenMPI refuses as aliased send and receive buffers).
    fn framed(bytes: Vec<u8>) -> Vec<u8> {
        let mut b = Vec::with_capacity(bytes.len() + 1);
        b.push(0);
        b.extend(bytes);
        b
    }

    impl Comm for MpiComm {
        fn rank(&self) -> usize {
            self.world.rank() as usize
        }

        fn size(&self) -> usize {
            self.world.size() as usize
        }

        fn exchange(&mut self, to: Vec<(usize, Vec<u8>)>, from: &[usize]) -> Vec<Vec<u8>> {
            let world = &self.world;
            // Every send is posted before any receive, so that no pair of ranks waits on the other.
            mpi::request::scope(|scope| {
                let sends: Vec<_> =
                    to.iter().map(|(r, b)| world.process_at_rank(*r as i32).immediate_send(scope, &b[..])).collect();
                let got = from.iter().map(|&s| world.process_at_rank(s as i32).receive_vec::<u8>().0).collect();
                for s in sends {
                    s.wait();
                }
                got
            })
        }

        fn all_gather(&mut self, bytes: Vec<u8>) -> Vec<Vec<u8>> {
            let bytes = framed(bytes);
            let count = bytes.len() as Count;
            let mut counts = vec![0 as Count; self.size()];
            self.world.all_gather_into(&count, &mut counts[..]);
            let displs = displacements(&counts);
            let mut buf = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
            {
                let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
                self.world.all_gather_varcount_into(&bytes[..], &mut part);
            }
            split(&buf, &counts)
        }

        fn gather(&mut self, bytes: Vec<u8>) -> Option<Vec<Vec<u8>>> {
            let root = self.world.process_at_rank(0);
            let bytes = framed(bytes);
            let count = bytes.len() as Count;
            if self.rank() == 0 {
                let mut counts = vec![0 as Count; self.size()];
                root.gather_into_root(&count, &mut counts[..]);
                let displs = displacements(&counts);
                let mut buf = vec![0u8; counts.iter().map(|&c| c as usize).sum()];
                {
                    let mut part = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
                    root.gather_varcount_into_root(&bytes[..], &mut part);
                }
                Some(split(&buf, &counts))
            } else {
                root.gather_into(&count);
                root.gather_varcount_into(&bytes[..]);
                None
            }
        }
    }
}
