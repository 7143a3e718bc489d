//! The thread primitives of the parallel CPU step: raw views of the arrays the threads share
//! ([`Shared`]) and a spinning barrier between the passes ([`SpinBarrier`]).

/// A raw view of a slice shared by the threads of one parallel step. Within a pass every
/// thread writes only its own index range of the arrays that pass writes, and no thread reads
/// those arrays until the next barrier, so the views never alias a live write.
#[derive(Clone, Copy)]
pub(crate) struct Shared<T>(*mut T, usize);
// SAFETY: a `Shared` is only a pointer and a length; the threads of one parallel step use it
// under the rule above (disjoint writes within a pass, reads only of what no thread writes
// until the next barrier), so handing it to another thread cannot create a data race. The
// slice it points into outlives the step: `CpuSolver::steps_on` borrows it mutably for the
// whole parallel region.
unsafe impl<T> Send for Shared<T> {}
// SAFETY: as for `Send`: every access through a shared `&Shared` follows the same rule.
unsafe impl<T> Sync for Shared<T> {}

impl<T> Shared<T> {
    pub fn new(v: &mut [T]) -> Self {
        Shared(v.as_mut_ptr(), v.len())
    }

    /// The whole slice, to read.
    ///
    /// # Safety
    /// No thread writes the slice until the caller's next barrier.
    pub unsafe fn all(&self) -> &[T] {
        // SAFETY: the pointer and length came from a live `&mut [T]` (see `new`), and the
        // caller promises that nobody writes it while this borrow lives.
        unsafe { std::slice::from_raw_parts(self.0, self.1) }
    }

    /// This thread's own part of the slice, to write.
    ///
    /// # Safety
    /// `r` is within the slice and disjoint from every other thread's range, and no thread
    /// reads it until the caller's next barrier.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn part(&self, r: std::ops::Range<usize>) -> &mut [T] {
        debug_assert!(r.end <= self.1);
        // SAFETY: `r` lies within the slice (the caller's promise, checked in debug builds)
        // and no other reference to it is live (disjoint ranges, no readers until the barrier).
        unsafe { std::slice::from_raw_parts_mut(self.0.add(r.start), r.len()) }
    }
}

/// A barrier that spins (then yields), so the threads of a parallel step stay awake between
/// its passes: waking a sleeping pool thread costs more than a small model's pass.
pub(crate) struct SpinBarrier {
    count: std::sync::atomic::AtomicUsize,
    generation: std::sync::atomic::AtomicUsize,
    n: usize,
}

impl SpinBarrier {
    pub fn new(n: usize) -> Self {
        SpinBarrier {
            count: 0.into(),
            generation: 0.into(),
            n,
        }
    }
    /// Blocks until all `n` threads have called it.
    pub fn wait(&self) {
        use std::sync::atomic::Ordering::*;
        let g = self.generation.load(Acquire);
        if self.count.fetch_add(1, AcqRel) + 1 == self.n {
            self.count.store(0, Relaxed);
            self.generation.fetch_add(1, Release);
            return;
        }
        let mut spins = 0u32;
        while self.generation.load(Acquire) == g {
            spins += 1;
            if spins < 1 << 14 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }
}
