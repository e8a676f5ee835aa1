//! The thread pool every command runs in.
//!
//! The time loop itself runs on a pool thread (`install`): a parallel call
//! made from outside the pool hands its work over and sleeps on a futex,
//! which on a small bed costs more than the work; from inside, a one-thread
//! pool runs it inline.

/// Run `f` on a rayon pool of `threads` threads (0 = one per core).
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(f),
        // Thread creation failed (resource limits): run on the global pool.
        Err(_) => f(),
    }
}
