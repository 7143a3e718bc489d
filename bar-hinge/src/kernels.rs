//! Which vector code runs the CPU step: the widest the CPU's features allow, or, on request,
//! the quickest of a short timed trial among them ([`Kernels::Timed`]).

use crate::lanes::Layout;

/// Which vector code runs the CPU step. Every choice computes the same IEEE operations, so
/// they give the same bits; they differ only in speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// The widest the CPU has (detected at run time): AVX-512, else AVX2, else portable.
    /// On every host measured so far the widest was also the quickest, and a timed choice
    /// on a noisy virtual machine sometimes picked a slower one (BENCHMARKS.md).
    #[default]
    Auto,
    /// The quickest on this CPU and model: `CpuSolver::with_kernels` times a few steps of
    /// each set the CPU has ([`Kernels::available`]) and keeps the widest unless another is
    /// at least 10 % quicker (for cores whose wide gathers are slow).
    Timed,
    /// AVX-512 (F and VL): sixteen lanes, each vector fetched by one load and shuffles
    /// instead of gathers (x86-64 CPUs with AVX-512F and AVX-512VL).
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

    /// How the step stores forces and normals for these kernels (resolved first): the
    /// AVX-512 kernels load each lane's vector whole ([`Layout::Slots`]), the others gather
    /// x, y and z ([`Layout::Blocks`]).
    pub fn layout(self) -> Layout {
        match self.resolve() {
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx512 => <crate::lanes::Avx512 as crate::lanes::Loads>::LAYOUT,
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx2 => <crate::lanes::Avx2 as crate::lanes::Loads>::LAYOUT,
            _ => <crate::lanes::Scalar as crate::lanes::Loads>::LAYOUT,
        }
    }

    /// Lower-case name: `avx512`, `avx2`, `portable` (or `auto`).
    pub fn name(self) -> &'static str {
        match self {
            Kernels::Auto => "auto",
            Kernels::Timed => "timed",
            Kernels::Avx512 => "avx512",
            Kernels::Avx2 => "avx2",
            Kernels::Portable => "portable",
        }
    }

    /// What runs on this CPU when `self` is asked for: a choice the CPU lacks falls back to
    /// the next narrower one, [`Kernels::Auto`] (and [`Kernels::Timed`], untimed) to the
    /// widest present.
    pub fn resolve(self) -> Kernels {
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl");
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            match self {
                Kernels::Auto | Kernels::Timed | Kernels::Avx512 if avx512 => Kernels::Avx512,
                Kernels::Auto | Kernels::Timed | Kernels::Avx512 | Kernels::Avx2 if avx2 => {
                    Kernels::Avx2
                }
                _ => Kernels::Portable,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Kernels::Portable
    }
}
