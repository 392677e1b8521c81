//! Parallel helpers: when a per-particle loop runs on all threads. Every module that splits its work over
//! threads asks here, so that the choice (and, later, the communication of a distributed run) has one place.

/// Systems at least this large run their per-particle loops on all threads (below, the cost of waking
/// threads exceeds the work). Element-wise loops give the same bits either way.
pub const PARALLEL_MIN: usize = 4096;

/// Whether a per-particle loop over `n` particles should run in parallel: large enough, and more than
/// one thread.
pub fn parallel(n: usize) -> bool {
    n >= PARALLEL_MIN && rayon::current_num_threads() > 1
}
