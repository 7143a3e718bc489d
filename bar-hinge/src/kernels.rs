//! Which vector code runs the CPU step: chosen at run time by a short timed trial among the
//! sets the CPU's features allow (gathers are slow on some cores that have AVX-512, so the
//! widest set is not always the fastest).

/// Which vector code runs the CPU step. Every choice computes the same IEEE operations, so
/// they give the same bits; they differ only in speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// The fastest on this CPU and model: `CpuSolver::new` times a few steps of each set the
    /// CPU has ([`Kernels::available`]) and keeps the quickest. Where a single set is wanted
    /// without timing, [`Kernels::resolve`] gives the widest present.
    #[default]
    Auto,
    /// AVX-512F: sixteen-lane gather instructions (x86-64 CPUs with AVX-512F).
    Avx512,
    /// AVX2: eight-lane gather instructions (x86-64 CPUs with AVX2).
    Avx2,
    /// Lane-by-lane loads and the compiler's baseline vector unit (SSE2 on x86-64, NEON on
    /// aarch64): runs anywhere.
    Portable,
}

impl Kernels {
    /// Every set this CPU can run, widest first (the candidates of [`Kernels::Auto`]'s trial).
    pub fn available() -> Vec<Kernels> {
        let mut v = Vec::new();
        for k in [Kernels::Avx512, Kernels::Avx2, Kernels::Portable] {
            let r = k.resolve();
            if !v.contains(&r) {
                v.push(r);
            }
        }
        v
    }

    /// Lower-case name: `avx512`, `avx2`, `portable` (or `auto`).
    pub fn name(self) -> &'static str {
        match self {
            Kernels::Auto => "auto",
            Kernels::Avx512 => "avx512",
            Kernels::Avx2 => "avx2",
            Kernels::Portable => "portable",
        }
    }

    /// What runs on this CPU when `self` is asked for: a choice the CPU lacks falls back to
    /// the next narrower one, [`Kernels::Auto`] to the widest present.
    pub fn resolve(self) -> Kernels {
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = std::arch::is_x86_feature_detected!("avx512f");
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            match self {
                Kernels::Auto | Kernels::Avx512 if avx512 => Kernels::Avx512,
                Kernels::Auto | Kernels::Avx512 | Kernels::Avx2 if avx2 => Kernels::Avx2,
                _ => Kernels::Portable,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Kernels::Portable
    }
}
