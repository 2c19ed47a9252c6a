//! Where the pipeline's work runs: on rayon's pool, not on the caller's thread.
//!
//! Every stage forks work in many small pieces (`rayon::join` and parallel iterators, a few
//! hundred times per layout). Forked from a thread outside the pool, each piece is injected
//! into the pool's queue and the caller sleeps until a worker has run it — two thread
//! wake-ups per fork, and a third thread competing for the cores; forked from a worker, the
//! pieces go on its own deque and the other workers steal them. So the public stage entry
//! points ([`crate::pipeline::topology`], [`crate::chart::build_layout`],
//! [`crate::quad::quadrangulate`]) run their body on the pool with [`on_pool`], and so does
//! the `remesh` command once its input is loaded (with the loading on a worker too, the peak
//! on horse.ply subdivided to 3.1M vertices rose from 3.70 to 3.82 GB — the allocator's
//! per-thread arenas, presumably; loaded on the calling thread, 3.63 GB).
//!
//! Measured on 2 cores (`bench --runs 7`, two runs each, interleaved): horse.ply's T-junction
//! removal 61–62 → 55–56 ms and `t_tot` 0.210–0.212 → 0.203–0.204 s; rocker-arm.obj's whole
//! remesh 0.116–0.122 → 0.113–0.114 s; on the 5K-vertex meshes the gain is within the runs'
//! spread. The results are the same (the 16 reference runs' outputs byte for byte): only which
//! thread runs what changes.

/// Runs `f` on a worker of rayon's global pool (at once when the caller is one already) and
/// returns its result; the calling thread waits.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

#[cfg(test)]
mod tests {
    use super::on_pool;

    #[test]
    fn runs_on_a_worker_and_returns_the_result() {
        assert!(rayon::current_thread_index().is_none());
        let (inside, value) = on_pool(|| (rayon::current_thread_index().is_some(), 6 * 7));
        assert!(inside);
        assert_eq!(value, 42);
        // Nested: already on the pool, run in place.
        let nested = on_pool(|| {
            let here = rayon::current_thread_index();
            on_pool(move || rayon::current_thread_index() == here)
        });
        assert!(nested);
    }
}
