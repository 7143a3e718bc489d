//! Which vector code runs the CPU step: by default the one measured quickest on the CPU's
//! features and vendor, or, on request, the quickest of a short timed trial among them
//! ([`Kernels::Timed`]).

use crate::lanes::Layout;

/// Which vector code runs the CPU step. Every choice computes the same IEEE operations, so
/// they give the same bits; they differ only in speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernels {
    /// Chosen by the CPU's features (detected at run time) and vendor: on AMD (and Hygon)
    /// CPUs with AVX-512F and VL the gather-free [`Kernels::Avx512`] (1.6–1.9× the gathering
    /// set's speed on Zen 5), on other CPUs with AVX-512F [`Kernels::Avx512Gather`] (the set
    /// measured on the Intel hosts), else AVX2 (gather-free [`Kernels::Avx2Free`] on AMD and
    /// Hygon), else portable. A timed choice on a noisy virtual machine sometimes picked a
    /// slower set (BENCHMARKS.md), so this is by flags.
    #[default]
    Auto,
    /// The quickest on this CPU and model: `CpuSolver::with_kernels` times a few steps of
    /// each set the CPU has ([`Kernels::available`]) and keeps [`Kernels::Auto`]'s choice
    /// unless another is at least 10 % quicker.
    Timed,
    /// AVX-512 (F and VL): sixteen lanes, each vector fetched by one load and shuffles
    /// instead of gathers (x86-64 CPUs with AVX-512F and AVX-512VL; for cores whose gathers
    /// are slow, as AMD's).
    Avx512,
    /// AVX-512F with sixteen-lane gather instructions (x86-64 CPUs with AVX-512F).
    Avx512Gather,
    /// AVX2: eight-lane gather instructions (x86-64 CPUs with AVX2).
    Avx2,
    /// AVX2 without gathers: each vector fetched by one 128-bit load and shuffles (x86-64
    /// CPUs with AVX2; for cores whose gathers are slow, as AMD's).
    Avx2Free,
    /// Lane-by-lane loads and the compiler's baseline vector unit (SSE2 on x86-64, NEON on
    /// aarch64): runs anywhere.
    Portable,
}

impl Kernels {
    /// Every set this CPU can run, [`Kernels::Auto`]'s choice first, then widest first (the
    /// candidates of [`Kernels::Timed`]'s trial).
    pub fn available() -> Vec<Kernels> {
        let mut v = Vec::new();
        for k in [
            Kernels::Auto,
            Kernels::Avx512,
            Kernels::Avx512Gather,
            Kernels::Avx2,
            Kernels::Avx2Free,
            Kernels::Portable,
        ] {
            let r = k.resolve();
            if !v.contains(&r) {
                v.push(r);
            }
        }
        v
    }

    /// How the step stores forces and normals for these kernels (resolved first): the
    /// gather-free sets ([`Kernels::Avx512`], [`Kernels::Avx2Free`]) load each lane's vector
    /// whole ([`Layout::Packed`]), the others gather or load x, y and z ([`Layout::Blocks`]).
    pub fn layout(self) -> Layout {
        match self.resolve() {
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx512 => <crate::lanes::Avx512 as crate::lanes::Loads>::LAYOUT,
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx512Gather => <crate::lanes::Avx512Gather as crate::lanes::Loads>::LAYOUT,
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx2 => <crate::lanes::Avx2 as crate::lanes::Loads>::LAYOUT,
            #[cfg(target_arch = "x86_64")]
            Kernels::Avx2Free => <crate::lanes::Avx2Free as crate::lanes::Loads>::LAYOUT,
            _ => <crate::lanes::Scalar as crate::lanes::Loads>::LAYOUT,
        }
    }

    /// Lower-case name: `avx512`, `avx512-gather`, `avx2`, `avx2-free`, `portable` (or
    /// `auto`, `timed`).
    pub fn name(self) -> &'static str {
        match self {
            Kernels::Auto => "auto",
            Kernels::Timed => "timed",
            Kernels::Avx512 => "avx512",
            Kernels::Avx512Gather => "avx512-gather",
            Kernels::Avx2 => "avx2",
            Kernels::Avx2Free => "avx2-free",
            Kernels::Portable => "portable",
        }
    }

    /// What runs on this CPU when `self` is asked for: a choice the CPU lacks falls back to
    /// the next narrower one ([`Kernels::Avx512`] to [`Kernels::Avx512Gather`] without VL),
    /// [`Kernels::Auto`] (and [`Kernels::Timed`], untimed) to the choice it documents.
    pub fn resolve(self) -> Kernels {
        #[cfg(target_arch = "x86_64")]
        {
            let f = std::arch::is_x86_feature_detected!("avx512f");
            let vl = f && std::arch::is_x86_feature_detected!("avx512vl");
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let slow = slow_gathers();
            let asked = match self {
                Kernels::Auto | Kernels::Timed if vl && slow => Kernels::Avx512,
                Kernels::Auto | Kernels::Timed if f => Kernels::Avx512Gather,
                Kernels::Auto | Kernels::Timed if slow => Kernels::Avx2Free,
                Kernels::Auto | Kernels::Timed => Kernels::Avx2,
                k => k,
            };
            match asked {
                Kernels::Avx512 if vl => Kernels::Avx512,
                Kernels::Avx512 | Kernels::Avx512Gather if f => Kernels::Avx512Gather,
                Kernels::Avx2Free if avx2 => Kernels::Avx2Free,
                Kernels::Avx512 | Kernels::Avx512Gather | Kernels::Avx2 if avx2 => Kernels::Avx2,
                _ => Kernels::Portable,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Kernels::Portable
    }
}

/// Whether the CPU's vendor is one whose AVX-512 gathers were measured slow: AMD (Zen 5: a
/// sixteen-lane `vgatherdps` about 17 cycles, BENCHMARKS.md), and Hygon, whose cores are
/// AMD's.
#[cfg(target_arch = "x86_64")]
fn slow_gathers() -> bool {
    // SAFETY: `cpuid` exists on every x86-64 CPU; leaf 0 gives the vendor string.
    #[allow(unused_unsafe)]
    let r = unsafe { std::arch::x86_64::__cpuid(0) };
    let [b, d, c] = [r.ebx, r.edx, r.ecx].map(u32::to_le_bytes);
    let vendor = [b, d, c].concat();
    vendor == b"AuthenticAMD" || vendor == b"HygonGenuine"
}
