//! The solver's kernels on [`W`] elements at once: the twins of [`crate::math::f32x`]'s face,
//! crease and bar functions ([`face_angle_forces`], [`crease_forces`], [`bar_force`]), written
//! on lane arrays ([`L`], [`V`]) so that the compiler turns each operation into vector
//! instructions (AVX-512 or AVX2 in the solver's run-time-selected paths, SSE2 or NEON
//! otherwise), and the ways of loading lanes from the solver's arrays ([`Loads`]).
//!
//! Every lane does exactly the IEEE operations of the scalar function, in the same order, and
//! the scalar function's branches become selects ([`L::select`]): so a lane's result is
//! bit-identical to the scalar function's, whatever the vector width (the tests check this on
//! random and degenerate triangles and creases). Rust never fuses a multiply and an add on its
//! own, so enabling AVX-512 or FMA changes no result. Lanes past the end of a chunk are fed
//! copies of a real element and their results dropped.
//!
//! The kernels rely on the optimiser keeping lane arrays in vector registers: it does when
//! every helper is `#[inline(always)]` (a closure or an outlined call is compiled without the
//! caller's target features) and results leave as whole lane vectors (stores that mix the
//! lanes' x, y and z make it vectorise across coordinates instead: measured, half the speed).

// Lane loops index several arrays by the lane number: the form the vectoriser reads best.
#![allow(clippy::needless_range_loop)]

use glam::Vec3;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes per chunk: sixteen `f32`, one AVX-512 register (two AVX2 registers, four SSE or NEON
/// registers).
pub const W: usize = 16;

/// [`W`] lanes of `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct L(pub [f32; W]);

/// [`W`] lanes of a condition: all bits set (true) or clear (false) per lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(64))]
pub struct M(pub [u32; W]);

macro_rules! lanewise {
    ($a:expr, |$x:ident| $body:expr) => {{
        let a = $a;
        let mut r = [0.0f32; W];
        let mut i = 0;
        while i < W {
            let $x = a[i];
            r[i] = $body;
            i += 1;
        }
        r
    }};
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for L {
            type Output = L;
            #[inline(always)]
            fn $f(self, o: L) -> L {
                let mut r = [0.0f32; W];
                for i in 0..W {
                    r[i] = self.0[i] $op o.0[i];
                }
                L(r)
            }
        }
        impl $tr<f32> for L {
            type Output = L;
            #[inline(always)]
            fn $f(self, o: f32) -> L {
                self $op L::splat(o)
            }
        }
        impl $tr<L> for f32 {
            type Output = L;
            #[inline(always)]
            fn $f(self, o: L) -> L {
                L::splat(self) $op o
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

impl Neg for L {
    type Output = L;
    #[inline(always)]
    fn neg(self) -> L {
        L(lanewise!(self.0, |x| -x))
    }
}

macro_rules! cmp {
    ($name:ident, $op:tt) => {
        #[doc = concat!("Lane-wise `self ", stringify!($op), " o` (false where either is NaN).")]
        #[inline(always)]
        pub fn $name(self, o: L) -> M {
            let mut r = [0u32; W];
            for i in 0..W {
                r[i] = if self.0[i] $op o.0[i] { !0 } else { 0 };
            }
            M(r)
        }
    };
}

impl L {
    /// Every lane `x`.
    #[inline(always)]
    pub const fn splat(x: f32) -> L {
        L([x; W])
    }
    /// Lane-wise square root (IEEE, correctly rounded, as `f32::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> L {
        L(lanewise!(self.0, |x| x.sqrt()))
    }
    /// Lane-wise `|x|` (clears the sign bit, as `f32::abs`).
    #[inline(always)]
    pub fn abs(self) -> L {
        let mut r = [0.0f32; W];
        for i in 0..W {
            r[i] = f32::from_bits(self.0[i].to_bits() & 0x7fff_ffff);
        }
        L(r)
    }
    /// Lane-wise magnitude of `self` with the sign of `sign` (as `f32::copysign`).
    #[inline(always)]
    pub fn copysign(self, sign: L) -> L {
        let mut r = [0.0f32; W];
        for i in 0..W {
            r[i] = f32::from_bits(
                (self.0[i].to_bits() & 0x7fff_ffff) | (sign.0[i].to_bits() & 0x8000_0000),
            );
        }
        L(r)
    }
    /// Lane-wise: whether the sign bit is set (as `f32::is_sign_negative`).
    #[inline(always)]
    pub fn sign_negative(self) -> M {
        let mut r = [0u32; W];
        for i in 0..W {
            r[i] = ((self.0[i].to_bits() as i32) >> 31) as u32;
        }
        M(r)
    }
    /// Per lane, `a` where `m` is true, else `b` (what `if m { a } else { b }` gives).
    #[inline(always)]
    pub fn select(m: M, a: L, b: L) -> L {
        let mut r = [0.0f32; W];
        for i in 0..W {
            r[i] = f32::from_bits((a.0[i].to_bits() & m.0[i]) | (b.0[i].to_bits() & !m.0[i]));
        }
        L(r)
    }
    /// Lane-wise `f32::clamp(self, lo, hi)` (NaN stays NaN).
    #[inline(always)]
    pub fn clamp(self, lo: f32, hi: f32) -> L {
        let x = L::select(self.lt(L::splat(lo)), L::splat(lo), self);
        L::select(x.gt(L::splat(hi)), L::splat(hi), x)
    }
    cmp!(lt, <);
    cmp!(gt, >);
    cmp!(ge, >=);
    cmp!(eq, ==);
}

impl M {
    /// How many of the first `n` lanes are false.
    #[inline(always)]
    pub fn count_false(self, n: usize) -> u64 {
        self.0[..n].iter().filter(|&&m| m == 0).count() as u64
    }
}

impl BitAnd for M {
    type Output = M;
    #[inline(always)]
    fn bitand(self, o: M) -> M {
        let mut r = [0u32; W];
        for i in 0..W {
            r[i] = self.0[i] & o.0[i];
        }
        M(r)
    }
}

impl BitOr for M {
    type Output = M;
    #[inline(always)]
    fn bitor(self, o: M) -> M {
        let mut r = [0u32; W];
        for i in 0..W {
            r[i] = self.0[i] | o.0[i];
        }
        M(r)
    }
}

impl Not for M {
    type Output = M;
    #[inline(always)]
    fn not(self) -> M {
        let mut r = [0u32; W];
        for i in 0..W {
            r[i] = !self.0[i];
        }
        M(r)
    }
}

/// [`W`] lanes of a 3-vector, one [`L`] per coordinate; the operations are glam's `Vec3`
/// operations with the same formulas.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct V {
    /// x of every lane.
    pub x: L,
    /// y of every lane.
    pub y: L,
    /// z of every lane.
    pub z: L,
}

/// One cache line of the step's force and normal storage: [`W`] floats. A chunk's
/// [`W`] 3-vectors take [`Layout::lines`] of them, in the layout of the [`Loads`] that
/// wrote them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Line(pub [f32; W]);

impl Line {
    /// Every float zero.
    pub const ZERO: Line = Line([0.0; W]);
}

/// How a chunk's [`W`] 3-vectors (element forces, face normals) are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// Three lines: [`W`] x's, [`W`] y's, [`W`] z's (one vector store per coordinate; a
    /// lane's x, y and z are read by three gathers).
    #[default]
    Blocks,
    /// Three lines: `(x, y, z)` lane after lane, packed, so that a lane's vector is one
    /// 16-byte load (and an in-register transpose; the fourth float, the next lane's x, is
    /// dropped, so the arrays end with a float to spare). For cores whose gathers are slow:
    /// on AMD Zen 5 a sixteen-lane `vgatherdps` takes about 17 cycles even from L1. The
    /// gather-free sets ([`Avx512`], [`Avx2Free`]) stored `(x, y, z, 0)` slots before
    /// 2026-12-25: a quarter more memory and more shuffles a store (packing made the AVX-512
    /// step up to 20 % quicker, the AVX2 one 22–24 %: BENCHMARKS.md).
    Packed,
}

impl Layout {
    /// Lines per chunk.
    pub const fn lines(self) -> usize {
        match self {
            Layout::Blocks | Layout::Packed => 3,
        }
    }
    /// Float offset of lane `l`'s x in a chunk.
    pub const fn lane_offset(self, l: usize) -> usize {
        match self {
            Layout::Blocks => l,
            Layout::Packed => 3 * l,
        }
    }
    /// Float offset of the y after an x (z is as far again).
    pub const fn stride(self) -> usize {
        match self {
            Layout::Blocks => W,
            Layout::Packed => 1,
        }
    }
}

/// `v` as [`Layout::Blocks`] lines (`out`: three).
#[inline(always)]
fn store_blocks(v: V, out: &mut [Line]) {
    out[0] = Line(v.x.0);
    out[1] = Line(v.y.0);
    out[2] = Line(v.z.0);
}

impl V {
    /// Every lane zero.
    pub const ZERO: V = V {
        x: L::splat(0.0),
        y: L::splat(0.0),
        z: L::splat(0.0),
    };
    /// Lane `i` as a `Vec3`.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Vec3 {
        Vec3::new(self.x.0[i], self.y.0[i], self.z.0[i])
    }
    /// `Vec3::dot`: `(x·x') + (y·y') + (z·z')`.
    #[inline(always)]
    pub fn dot(self, o: V) -> L {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// `Vec3::cross`.
    #[inline(always)]
    pub fn cross(self, o: V) -> V {
        V {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }
    /// `Vec3::length_squared`.
    #[inline(always)]
    pub fn length_squared(self) -> L {
        self.dot(self)
    }
    /// `Vec3::length`.
    #[inline(always)]
    pub fn length(self) -> L {
        self.dot(self).sqrt()
    }
    /// Per lane, `a` where `m` is true, else `b`.
    #[inline(always)]
    pub fn select(m: M, a: V, b: V) -> V {
        V {
            x: L::select(m, a.x, b.x),
            y: L::select(m, a.y, b.y),
            z: L::select(m, a.z, b.z),
        }
    }
}

impl Add for V {
    type Output = V;
    #[inline(always)]
    fn add(self, o: V) -> V {
        V {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for V {
    type Output = V;
    #[inline(always)]
    fn sub(self, o: V) -> V {
        V {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        V {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

impl Mul<L> for V {
    type Output = V;
    #[inline(always)]
    fn mul(self, s: L) -> V {
        V {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}

impl Div<L> for V {
    type Output = V;
    #[inline(always)]
    fn div(self, s: L) -> V {
        V {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

/// [`crate::math::atan2_f32`] on every lane (its branches as selects).
#[inline(always)]
pub fn atan2(y: L, x: L) -> L {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay.gt(ax);
    let lo = L::select(swap, ax, ay);
    let hi = L::select(swap, ay, ax);
    let big = lo.gt(0.414_213_57 * hi);
    let num = L::select(big, lo - hi, lo);
    let den = L::select(big, lo + hi, hi);
    let base = L::select(big, L::splat(FRAC_PI_4), L::splat(0.0));
    let r = base + crate::math::atan_poly(num / den);
    let r = L::select(swap, FRAC_PI_2 - r, r);
    let r = L::select(x.lt(L::splat(0.0)), PI - r, r);
    let general = r.copysign(y);
    // hi == 0: both zero, the signed-zero cases of atan2.
    let at_zero = L::select(
        x.sign_negative(),
        L::splat(PI).copysign(y),
        L::splat(0.0).copysign(y),
    );
    L::select(hi.eq(L::splat(0.0)), at_zero, general)
}

/// [`crate::math::f32x::face_angle_forces`] on every lane: the unit normals and the forces on
/// the three corners.
#[inline(always)]
pub fn face_angle_forces(a: V, b: V, c: V, rest: [L; 3], k: L, guard: f32) -> (V, [V; 3]) {
    let (d0, d1, d2) = (b - a, c - b, a - c);
    let raw = d0.cross(-d2);
    let twice_area = raw.length();
    let degenerate = twice_area.eq(L::splat(0.0));
    let n = raw / twice_area;
    let g2 = L::splat(guard * guard);
    let (l0, l1, l2) = (
        d0.length_squared(),
        d1.length_squared(),
        d2.length_squared(),
    );
    let (w0, w1, w2) = (
        corner_weight(n, d0, l0, g2),
        corner_weight(n, d1, l1, g2),
        corner_weight(n, d2, l2, g2),
    );
    let (ok0, ok1, ok2) = (l0.ge(g2), l1.ge(g2), l2.ge(g2));
    let sa = corner_stress(k, rest[0], twice_area, -d0.dot(d2), ok0 & ok2);
    let sb = corner_stress(k, rest[1], twice_area, -d1.dot(d0), ok1 & ok0);
    let sc = corner_stress(k, rest[2], twice_area, -d2.dot(d1), ok2 & ok1);
    let fa = w0 * (sa - sb) + w2 * (sa - sc);
    let fb = w0 * (sb - sa) + w1 * (sb - sc);
    let fc = w2 * (sc - sa) + w1 * (sc - sb);
    (
        V::select(degenerate, V::ZERO, n),
        [
            V::select(degenerate, V::ZERO, fa),
            V::select(degenerate, V::ZERO, fb),
            V::select(degenerate, V::ZERO, fc),
        ],
    )
}

/// `n × d / |d|²`, or zero where the side is shorter than the guard.
#[inline(always)]
fn corner_weight(n: V, d: V, l: L, g2: L) -> V {
    V::select(l.lt(g2), V::ZERO, n.cross(d) / l)
}

/// `k (α0 − α)` with α = atan2(2·area, dot), or zero where `ok` is false.
#[inline(always)]
fn corner_stress(k: L, rest: L, twice_area: L, dot: L, ok: M) -> L {
    L::select(ok, k * (rest - atan2(twice_area, dot)), L::splat(0.0))
}

/// [`crate::math::f32x::crease_step`] on every lane, from the four node positions
/// `[p1, p2, p3, p4]`, the two face normals, the stiffness, the target and the last θ.
/// Returns the new θ, the forces on the four nodes and which lanes pushed (false: a guard
/// skipped the crease; θ is then the old one if the crease itself collapsed).
#[inline(always)]
pub fn crease_forces(
    p: [V; 4],
    n1: V,
    n2: V,
    k: L,
    target: L,
    theta: L,
    guard: f32,
) -> (L, [V; 4], M) {
    use std::f32::consts::PI;
    let [p1, p2, p3, p4] = p;
    let guard = L::splat(guard);
    // Axis.
    let e = p4 - p3;
    let len = e.length();
    let axis_ok = !len.lt(guard);
    let inv = 1.0 / len;
    let eh = e * inv;
    // Fold angle, unwrapped against the last step's.
    let x = n1.dot(n2).clamp(-1.0, 1.0);
    let y = n1.cross(eh).dot(n2);
    let raw = atan2(y, x);
    let tau = 2.0 * PI;
    let diff = raw - theta;
    let diff = L::select(
        diff.lt(L::splat(-5.0)),
        diff + tau,
        L::select(diff.gt(L::splat(5.0)), diff - tau, diff),
    );
    let new_theta = L::select(axis_ok, theta + diff, theta);
    // Lever arms.
    let (v1, v2) = (p1 - p3, p2 - p3);
    let h1 = eh.cross(v1).length();
    let h2 = eh.cross(v2).length();
    let lever_ok = !(h1.lt(guard) | h2.lt(guard));
    let t1 = eh.dot(v1) * inv;
    let t2 = eh.dot(v2) * inv;
    let g1 = n1 / h1;
    let g2 = n2 / h2;
    let g = [
        g1,
        g2,
        -(g1 * (1.0 - t1) + g2 * (1.0 - t2)),
        -(g1 * t1 + g2 * t2),
    ];
    let mag = k * (target - new_theta);
    let ok = axis_ok & lever_ok;
    let f = [
        V::select(ok, g[0] * mag, V::ZERO),
        V::select(ok, g[1] * mag, V::ZERO),
        V::select(ok, g[2] * mag, V::ZERO),
        V::select(ok, g[3] * mag, V::ZERO),
    ];
    (new_theta, f, ok)
}

/// [`crate::bar_force`] on every lane: axial plus damping force on each bar's first
/// node from its two ends' positions and velocities.
#[inline(always)]
pub fn bar_force(pi: V, pj: V, vi: V, vj: V, rest: L, k: L, c: L) -> V {
    let d = pj - pi;
    let l = d.length();
    let axial = V::select(l.eq(L::splat(0.0)), V::ZERO, d * (k * (l - rest) / l));
    axial + (vj - vi) * c
}

/// How a chunk's lanes are loaded from the solver's arrays and its results stored:
/// [`Scalar`] loads on any CPU, the gather instructions of AVX2 ([`Avx2`]) or AVX-512
/// ([`Avx512Gather`]), or one load per lane and a transpose ([`Avx2Free`], [`Avx512`]). All
/// load the same values.
///
/// # Safety
/// Implementations may skip bounds checks: every index must be in bounds (the plan's indices
/// are checked when it is built), [`Loads::vec3s`] offsets are multiples of 3, every
/// position it reads must have another after it (the solver's position and velocity arrays
/// end with a padding element), and [`Avx2`] and [`Avx2Free`] may only be used on a CPU with
/// AVX2, [`Avx512Gather`] with AVX-512F, [`Avx512`] with AVX-512F and VL.
pub unsafe trait Loads {
    /// Lane `i` = the position whose x is float `at[i]` of `src` (`at[i]` = 3 × its index:
    /// the plan stores positions' offsets, so that no lane multiplies). The one-load sets
    /// read 16 bytes at each position, its x, y and z and the next one's x (dropped): every
    /// position read must have another after it, as the trait says. Unmasked loads of
    /// precomputed offsets: on AMD Zen 5 the masked 12-byte loads, and an address
    /// computation per lane, made the step slower (BENCHMARKS.md).
    ///
    /// # Safety
    /// See the trait.
    unsafe fn vec3s(src: &[Vec3], at: &[u32; W]) -> V;
    /// How these loads expect forces and normals to be stored, and [`Loads::store`] stores
    /// them.
    const LAYOUT: Layout;
    /// Lane `i` = the vector whose x is `src[at[i]]` and whose y and z follow at
    /// [`Layout::stride`] (lines of [`Loads::LAYOUT`] seen as floats). The sets that load a
    /// lane whole read four floats from `at[i]`: those must be in bounds.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn flat(src: &[f32], at: &[u32; W]) -> V;
    /// Lane `i` = the sum of the vectors [`Loads::flat`] reads at `rows[0][i]`,
    /// `rows[1][i]`, ..., added in that order to zero (a node chunk's gather).
    ///
    /// # Safety
    /// See the trait.
    #[inline(always)]
    unsafe fn sum_rows(src: &[f32], rows: &[[u32; W]]) -> V {
        let mut sum = V::ZERO;
        for row in rows {
            // SAFETY: the caller's promise.
            sum = sum + unsafe { Self::flat(src, row) };
        }
        sum
    }
    /// Integrates a chunk of nodes (`p`, `v` and `fixed` theirs, at most [`W`], lane `l` of
    /// `sum` the force on node `l`): `v += F Δt`, `p += v Δt`, or `v = 0` where fixed.
    ///
    /// # Safety
    /// See the trait.
    #[inline(always)]
    unsafe fn integrate(sum: V, dt: f32, fixed: &[bool], p: &mut [Vec3], v: &mut [Vec3]) {
        integrate_lanes(sum, dt, fixed, p, v);
    }
    /// Stores `v` as one chunk of [`Loads::LAYOUT`]: `out` has [`Layout::lines`] lines.
    ///
    /// # Safety
    /// See the trait.
    unsafe fn store(v: V, out: &mut [Line]);
}

/// [`Loads::integrate`] one node at a time.
#[inline(always)]
fn integrate_lanes(sum: V, dt: f32, fixed: &[bool], p: &mut [Vec3], v: &mut [Vec3]) {
    for (l, ((p, v), &fixed)) in p.iter_mut().zip(v.iter_mut()).zip(fixed).enumerate() {
        if fixed {
            *v = Vec3::ZERO;
            continue;
        }
        *v += sum.lane(l) * dt;
        *p += *v * dt;
    }
}

/// `v`'s floats, x, y, z of each in turn.
#[inline(always)]
fn floats(v: &[Vec3]) -> &[f32] {
    // SAFETY: glam's `Vec3` is `repr(C)`, three `f32`s with no padding.
    unsafe { std::slice::from_raw_parts(v.as_ptr().cast::<f32>(), 3 * v.len()) }
}

/// Loads one lane at a time, bounds-checked.
pub struct Scalar;

// SAFETY: every load is a bounds-checked slice index.
unsafe impl Loads for Scalar {
    const LAYOUT: Layout = Layout::Blocks;
    #[inline(always)]
    unsafe fn vec3s(src: &[Vec3], at: &[u32; W]) -> V {
        let f = floats(src);
        let (mut x, mut y, mut z) = ([0.0f32; W], [0.0f32; W], [0.0f32; W]);
        for i in 0..W {
            let o = at[i] as usize;
            x[i] = f[o];
            y[i] = f[o + 1];
            z[i] = f[o + 2];
        }
        V {
            x: L(x),
            y: L(y),
            z: L(z),
        }
    }
    #[inline(always)]
    unsafe fn flat(src: &[f32], at: &[u32; W]) -> V {
        let (mut x, mut y, mut z) = ([0.0f32; W], [0.0f32; W], [0.0f32; W]);
        for i in 0..W {
            let o = at[i] as usize;
            x[i] = src[o];
            y[i] = src[o + W];
            z[i] = src[o + 2 * W];
        }
        V {
            x: L(x),
            y: L(y),
            z: L(z),
        }
    }
    #[inline(always)]
    unsafe fn store(v: V, out: &mut [Line]) {
        store_blocks(v, out);
    }
}

/// Loads with AVX2's `vgatherdps`, eight lanes per instruction (on the Intel hosts faster
/// than eight loads and inserts, which all queue on one shuffle port there; [`Avx2Free`] is
/// the gather-free set for AMD's cores).
#[cfg(target_arch = "x86_64")]
pub struct Avx2;

#[cfg(target_arch = "x86_64")]
const _: () = assert!(
    W == 16,
    "the AVX2 and AVX-512 loads are written for sixteen lanes"
);

/// `L` ↔ two AVX registers.
#[cfg(target_arch = "x86_64")]
type Halves = [std::arch::x86_64::__m256; 2];

#[cfg(target_arch = "x86_64")]
// SAFETY: the gathers read only `src[at[i]]` (and the two floats after it, or the blocks W
// and 2W on), in bounds by the trait's contract, on a CPU with AVX2 by the same contract.
unsafe impl Loads for Avx2 {
    const LAYOUT: Layout = Layout::Blocks;
    #[inline(always)]
    unsafe fn vec3s(src: &[Vec3], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&o| (o as usize) + 2 < 3 * src.len()));
        // SAFETY: every offset is in bounds (the trait's contract, checked above in debug
        // builds), so each gathered address lies inside `src`; the caller has the CPU
        // feature these instructions need (the trait's contract); the transmutes are between
        // types of the same size and layout (sixteen `f32`s).
        unsafe {
            let base = src.as_ptr().cast::<f32>();
            let i0 = _mm256_loadu_si256(at.as_ptr().cast());
            let i1 = _mm256_loadu_si256(at.as_ptr().add(8).cast());
            let x = std::mem::transmute::<Halves, L>([
                _mm256_i32gather_ps::<4>(base, i0),
                _mm256_i32gather_ps::<4>(base, i1),
            ]);
            let y = std::mem::transmute::<Halves, L>([
                _mm256_i32gather_ps::<4>(base.add(1), i0),
                _mm256_i32gather_ps::<4>(base.add(1), i1),
            ]);
            let z = std::mem::transmute::<Halves, L>([
                _mm256_i32gather_ps::<4>(base.add(2), i0),
                _mm256_i32gather_ps::<4>(base.add(2), i1),
            ]);
            V { x, y, z }
        }
    }
    #[inline(always)]
    unsafe fn flat(src: &[f32], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&i| (i as usize) + 2 * W < src.len()));
        // SAFETY: every index is in bounds (the trait's contract, checked above in debug
        // builds), so each gathered address lies inside `src`; the caller has the CPU
        // feature these instructions need (the trait's contract); the transmutes are between
        // types of the same size and layout (sixteen `f32`s).
        unsafe {
            let base = src.as_ptr();
            let i0 = _mm256_loadu_si256(at.as_ptr().cast());
            let i1 = _mm256_loadu_si256(at.as_ptr().add(8).cast());
            let x = std::mem::transmute::<Halves, L>([
                _mm256_i32gather_ps::<4>(base, i0),
                _mm256_i32gather_ps::<4>(base, i1),
            ]);
            let y = std::mem::transmute::<Halves, L>([
                _mm256_i32gather_ps::<4>(base.add(W), i0),
                _mm256_i32gather_ps::<4>(base.add(W), i1),
            ]);
            let z = std::mem::transmute::<Halves, L>([
                _mm256_i32gather_ps::<4>(base.add(2 * W), i0),
                _mm256_i32gather_ps::<4>(base.add(2 * W), i1),
            ]);
            V { x, y, z }
        }
    }
    #[inline(always)]
    unsafe fn store(v: V, out: &mut [Line]) {
        store_blocks(v, out);
    }
}

/// Loads with AVX2 without gathers, forces and normals in [`Layout::Packed`]: what [`Avx512`]
/// does, on eight-lane registers. Each lane's position or vector (a 128-bit load) goes into
/// one half of a register, and an in-lane 4 × 4 transpose makes the x, y and z halves;
/// stores interleave them back by permutes and blends. For AMD cores without AVX-512,
/// whose gathers are slow (packed rather than in 16-byte slots: the step 22–24 % quicker on
/// the Zen 5 host of BENCHMARKS.md, running these kernels).
#[cfg(target_arch = "x86_64")]
pub struct Avx2Free;

/// `V` from lane `l`'s `(x, y, z, ·)` as `row(l)` loads it into a 128-bit register, eight
/// lanes a half: AVX2's form of [`rows_transposed!`]. Needs AVX and an `unsafe` block.
#[cfg(target_arch = "x86_64")]
macro_rules! rows_transposed_avx2 {
    ($row:expr) => {{
        let row = $row;
        let mut out = [[_mm256_setzero_ps(); 2]; 3];
        for h in 0..2 {
            let q0 = _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(8 * h)), row(8 * h + 4));
            let q1 =
                _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(8 * h + 1)), row(8 * h + 5));
            let q2 =
                _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(8 * h + 2)), row(8 * h + 6));
            let q3 =
                _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(row(8 * h + 3)), row(8 * h + 7));
            let t0 = _mm256_castps_pd(_mm256_unpacklo_ps(q0, q1));
            let t1 = _mm256_castps_pd(_mm256_unpacklo_ps(q2, q3));
            let t2 = _mm256_castps_pd(_mm256_unpackhi_ps(q0, q1));
            let t3 = _mm256_castps_pd(_mm256_unpackhi_ps(q2, q3));
            out[0][h] = _mm256_castpd_ps(_mm256_unpacklo_pd(t0, t1));
            out[1][h] = _mm256_castpd_ps(_mm256_unpackhi_pd(t0, t1));
            out[2][h] = _mm256_castpd_ps(_mm256_unpacklo_pd(t2, t3));
        }
        // SAFETY: between types of the same size and layout (sixteen `f32`s).
        V {
            x: std::mem::transmute::<Halves, L>(out[0]),
            y: std::mem::transmute::<Halves, L>(out[1]),
            z: std::mem::transmute::<Halves, L>(out[2]),
        }
    }};
}

/// For [`Avx2Free`]'s packed stores: per register r of eight interleaved `(x, y, z)`
/// (floats 8r .. 8r + 8), each float's node.
#[cfg(target_arch = "x86_64")]
static PACK8: [[i32; 8]; 3] = [
    [0, 0, 0, 1, 1, 1, 2, 2],
    [2, 3, 3, 3, 4, 4, 4, 5],
    [5, 5, 6, 6, 6, 7, 7, 7],
];

#[cfg(target_arch = "x86_64")]
// SAFETY: on a CPU with AVX2 (the trait's contract); the loads of `vec3s` touch the three
// floats of `src[at[i]]` and the next element's first (in bounds: the trait's contract),
// those of `flat` a packed vector and the float after it (in bounds: the same).
unsafe impl Loads for Avx2Free {
    const LAYOUT: Layout = Layout::Packed;
    #[inline(always)]
    unsafe fn vec3s(src: &[Vec3], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&o| (o as usize) + 3 < 3 * src.len()));
        let base = src.as_ptr().cast::<f32>();
        // SAFETY: every position read has another element after it (the trait's contract,
        // checked above in debug builds), so each 16-byte load at a position stays inside
        // `src`; the caller has AVX2 (the trait's contract).
        unsafe { rows_transposed_avx2!(|l: usize| _mm_loadu_ps(base.add(at[l] as usize))) }
    }
    #[inline(always)]
    unsafe fn flat(src: &[f32], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&i| (i as usize) + 3 < src.len()));
        let base = src.as_ptr();
        // SAFETY: four floats from every offset are in bounds (the trait's contract, checked
        // above in debug builds), so each load stays inside `src`; the caller has AVX2.
        unsafe { rows_transposed_avx2!(|l: usize| _mm_loadu_ps(base.add(at[l] as usize))) }
    }
    #[inline(always)]
    unsafe fn store(v: V, out: &mut [Line]) {
        use std::arch::x86_64::*;
        // Through memory first, for the reason `Avx512::store` gives (its in-register
        // `opaque` needs AVX-512).
        let v = std::hint::black_box(v);
        debug_assert!(out.len() >= 3);
        // SAFETY: the caller has AVX2 (the trait's contract); the transmutes are between types
        // of the same size and layout (sixteen `f32`s); `out` has three lines (the trait's
        // contract), so the stores are in bounds.
        unsafe {
            let [x, y, z] = [v.x, v.y, v.z].map(|c| std::mem::transmute::<L, Halves>(c));
            // Per half, floats 8r .. 8r + 8 of its eight interleaved (x, y, z): each lane's
            // node by one permute of x, y and z, then its coordinate by two blends.
            let node = |r: usize| _mm256_loadu_si256(PACK8[r].as_ptr().cast());
            for h in 0..2 {
                let o = out.as_mut_ptr().cast::<f32>().add(24 * h);
                for r in 0..3 {
                    let [px, py, pz] =
                        [x[h], y[h], z[h]].map(|c| _mm256_permutevar8x32_ps(c, node(r)));
                    let f = match r {
                        0 => _mm256_blend_ps::<0x24>(_mm256_blend_ps::<0x92>(px, py), pz),
                        1 => _mm256_blend_ps::<0x49>(_mm256_blend_ps::<0x24>(px, py), pz),
                        _ => _mm256_blend_ps::<0x92>(_mm256_blend_ps::<0x49>(px, py), pz),
                    };
                    _mm256_storeu_ps(o.add(8 * r), f);
                }
            }
        }
    }
}

/// Register `q_j` of sixteen 3-vectors: 128-bit lane `k` holds lane `4k + j`'s
/// `(x, y, z, ·)`, as `$row(l)` loads lane `l`'s into a 128-bit register. Needs AVX-512F and
/// an `unsafe` block.
#[cfg(target_arch = "x86_64")]
macro_rules! quarter {
    ($row:expr, $j:expr) => {{
        let (row, j) = ($row, $j);
        let a = _mm512_castps128_ps512(row(j));
        let a = _mm512_insertf32x4::<1>(a, row(4 + j));
        let a = _mm512_insertf32x4::<2>(a, row(8 + j));
        _mm512_insertf32x4::<3>(a, row(12 + j))
    }};
}

/// The [`V`] of the four registers `q_j` of [`quarter!`]: a 4 × 4 transpose within each
/// 128-bit lane makes the x, y and z registers. Needs AVX-512F and an `unsafe` block.
#[cfg(target_arch = "x86_64")]
macro_rules! transposed {
    ($q0:expr, $q1:expr, $q2:expr, $q3:expr) => {{
        let (q0, q1, q2, q3) = ($q0, $q1, $q2, $q3);
        let t0 = _mm512_castps_pd(_mm512_unpacklo_ps(q0, q1));
        let t1 = _mm512_castps_pd(_mm512_unpacklo_ps(q2, q3));
        let t2 = _mm512_castps_pd(_mm512_unpackhi_ps(q0, q1));
        let t3 = _mm512_castps_pd(_mm512_unpackhi_ps(q2, q3));
        // SAFETY: between types of the same size and layout (sixteen `f32`s, eight `f64`s).
        V {
            x: std::mem::transmute::<__m512d, L>(_mm512_unpacklo_pd(t0, t1)),
            y: std::mem::transmute::<__m512d, L>(_mm512_unpackhi_pd(t0, t1)),
            z: std::mem::transmute::<__m512d, L>(_mm512_unpacklo_pd(t2, t3)),
        }
    }};
}

/// Sixteen 3-vectors into a [`V`], lane `l`'s loaded by `$row(l)` into a 128-bit register:
/// [`quarter!`] then [`transposed!`]. Needs AVX-512F and an `unsafe` block.
#[cfg(target_arch = "x86_64")]
macro_rules! rows_transposed {
    ($row:expr) => {{
        let row = $row;
        transposed!(
            quarter!(row, 0),
            quarter!(row, 1),
            quarter!(row, 2),
            quarter!(row, 3)
        )
    }};
}

/// Loads with AVX-512 (F and VL) without gathers: each lane's position or stored force or
/// normal ([`Layout::Packed`]) by one 128-bit load (its 12 bytes and the next one's x),
/// inserted four to a register, then eight in-lane shuffles (a 4 × 4 transpose per 128-bit
/// lane) make the x, y and z registers; stores interleave x, y and z back by six permutes
/// (`interleaved`). Packed rather than in 16-byte slots: a quarter less memory for the
/// forces, the step 11–20 % quicker at 4,225 nodes (BENCHMARKS.md).
///
/// On AMD Zen 5 a sixteen-lane `vgatherdps` takes about 17 cycles even from L1 (measured on
/// the reference machine, 2026-12-21), so three gathers per vector cost more than sixteen
/// loads and the shuffles: the step at 4,225 nodes went from 3,400–3,700 to about 7,000
/// steps/s on one thread (BENCHMARKS.md). [`Avx2Free`] does the same on AVX2;
/// [`Avx512Gather`] and [`Avx2`] keep the gathers and [`Layout::Blocks`].
#[cfg(target_arch = "x86_64")]
pub struct Avx512;

/// Sixteen `(x, y, z)` from their x, y and z registers, interleaved as they lie in memory
/// (lane after lane, packed: [`Layout::Packed`], and a chunk of positions): three registers,
/// by two `vpermt2ps` each ([`INTERLEAVE`]).
///
/// # Safety
/// The CPU has AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn interleaved(
    x: std::arch::x86_64::__m512,
    y: std::arch::x86_64::__m512,
    z: std::arch::x86_64::__m512,
) -> [std::arch::x86_64::__m512; 3] {
    use std::arch::x86_64::*;
    // SAFETY: sixteen `i32`s are read from an array of sixteen.
    let idx = |a: &[i32; W]| unsafe { _mm512_loadu_si512(a.as_ptr().cast()) };
    let t = &INTERLEAVE;
    // The x's and y's first, then the z's.
    let one = |q: usize| {
        let xy = _mm512_permutex2var_ps(x, idx(&t[q].0), y);
        _mm512_permutex2var_ps(xy, idx(&t[q].1), z)
    };
    [one(0), one(1), one(2)]
}

/// `a`, through an empty `asm!` that the optimiser cannot see into.
///
/// # Safety
/// The CPU has AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn opaque(a: std::arch::x86_64::__m512) -> std::arch::x86_64::__m512 {
    let mut a = a;
    // SAFETY: an empty template: nothing is read or written but the register itself.
    unsafe { std::arch::asm!("/* {0} */", inout(zmm_reg) a, options(pure, nomem, nostack)) };
    a
}

/// For [`Avx512`]'s integration, per register q of sixteen interleaved `(x, y, z)` (floats
/// 16q .. 16q + 16): the `vpermt2ps` indices that pick the x's (0 ..) and y's (16 ..), then
/// those that keep them (0 ..) and pick the z's (16 ..), and each float's node.
#[cfg(target_arch = "x86_64")]
static INTERLEAVE: [([i32; W], [i32; W], [i32; W]); 3] = {
    let mut t = [([0; W], [0; W], [0; W]); 3];
    let mut q = 0;
    while q < 3 {
        let mut f = 0;
        while f < W {
            let (node, c) = (((W * q + f) / 3) as i32, (W * q + f) % 3);
            t[q].0[f] = if c == 1 { 16 + node } else { node };
            t[q].1[f] = if c == 2 { 16 + node } else { f as i32 };
            t[q].2[f] = node;
            f += 1;
        }
        q += 1;
    }
    t
};

#[cfg(target_arch = "x86_64")]
// SAFETY: as for `Avx2`, on a CPU with AVX-512F and VL; the loads of `vec3s` touch the
// three floats of `src[at[i]]` and the next element's first (in bounds: the trait's
// contract), those of `flat` a packed vector and the float after it (in bounds: the same).
unsafe impl Loads for Avx512 {
    const LAYOUT: Layout = Layout::Packed;
    /// A whole chunk on the sixteen nodes' positions and velocities as they lie in memory
    /// (48 floats each, three registers): the sums are interleaved into that order, and
    /// every float gets the multiply and the add it gets one node at a time (fixed nodes
    /// masked: `v` = +0, `p` kept). A shorter chunk (the last) goes one node at a time.
    #[inline(always)]
    unsafe fn integrate(sum: V, dt: f32, fixed: &[bool], p: &mut [Vec3], v: &mut [Vec3]) {
        use std::arch::x86_64::*;
        if p.len() != W || v.len() != W || fixed.len() != W {
            return integrate_lanes(sum, dt, fixed, p, v);
        }
        // SAFETY: `p` and `v` hold 48 floats each and `fixed` 16 bytes (checked above), so
        // every unaligned load and store is in bounds; a `bool` is one byte, 0 or 1; the
        // caller has AVX-512F (the trait's contract); the transmutes are between types of
        // the same size (sixteen `f32`s).
        unsafe {
            let [x, y, z] = [sum.x, sum.y, sum.z].map(|c| std::mem::transmute::<L, __m512>(c));
            let dt = _mm512_set1_ps(dt);
            let flags = _mm512_cvtepu8_epi32(_mm_loadu_si128(fixed.as_ptr().cast()));
            let (pp, vp) = (p.as_mut_ptr().cast::<f32>(), v.as_mut_ptr().cast::<f32>());
            let forces = interleaved(x, y, z);
            for (q, (f, (_, _, node))) in forces.into_iter().zip(&INTERLEAVE).enumerate() {
                let node = _mm512_loadu_si512(node.as_ptr().cast());
                let node_flags = _mm512_permutexvar_epi32(node, flags);
                let free = _mm512_testn_epi32_mask(node_flags, node_flags);
                let (pq, vq) = (pp.add(W * q), vp.add(W * q));
                let nv = _mm512_maskz_mov_ps(
                    free,
                    _mm512_add_ps(_mm512_loadu_ps(vq), _mm512_mul_ps(f, dt)),
                );
                let old = _mm512_loadu_ps(pq);
                let np = _mm512_mask_mov_ps(old, free, _mm512_add_ps(old, _mm512_mul_ps(nv, dt)));
                _mm512_storeu_ps(vq, nv);
                _mm512_storeu_ps(pq, np);
            }
        }
    }
    #[inline(always)]
    unsafe fn vec3s(src: &[Vec3], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&o| (o as usize) + 3 < 3 * src.len()));
        let base = src.as_ptr().cast::<f32>();
        // SAFETY: every position read has another element after it (the trait's contract,
        // checked above in debug builds), so each 16-byte load at a position stays inside
        // `src`; the caller has the CPU feature these instructions need (the trait's contract).
        unsafe { rows_transposed!(|l: usize| _mm_loadu_ps(base.add(at[l] as usize))) }
    }
    #[inline(always)]
    unsafe fn flat(src: &[f32], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&i| (i as usize) + 3 < src.len()));
        let base = src.as_ptr();
        // SAFETY: four floats from every offset are in bounds (the trait's contract, checked
        // above in debug builds: a packed vector's three and the float after it, which the
        // arrays keep to spare), so each load stays inside `src`; the caller has the CPU
        // feature these instructions need (the trait's contract).
        unsafe { rows_transposed!(|l: usize| _mm_loadu_ps(base.add(at[l] as usize))) }
    }
    /// The vectors are summed as they are loaded, `(x, y, z, ·)` per lane (each coordinate
    /// gets the same additions in the same order), and transposed once at the end.
    #[inline(always)]
    unsafe fn sum_rows(src: &[f32], rows: &[[u32; W]]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(rows.iter().flatten().all(|&i| (i as usize) + 3 < src.len()));
        let base = src.as_ptr();
        // SAFETY: as in `flat`, for every row.
        unsafe {
            let mut acc = [_mm512_setzero_ps(); 4];
            for at in rows {
                let row = |l: usize| _mm_loadu_ps(base.add(at[l] as usize));
                for (j, a) in acc.iter_mut().enumerate() {
                    *a = _mm512_add_ps(*a, quarter!(row, j));
                }
            }
            transposed!(acc[0], acc[1], acc[2], acc[3])
        }
    }
    #[inline(always)]
    unsafe fn store(v: V, out: &mut [Line]) {
        use std::arch::x86_64::*;
        // The kernels' results pass through `opaque` first: fed straight into the shuffles
        // below, the optimiser re-vectorised the kernels themselves across x, y and z and
        // the faces pass took three times as long (measured). `std::hint::black_box` did the
        // same through memory, 2–5 % slower for the whole step (measured, 2026-12-25).
        // SAFETY: the caller has AVX-512F and VL (the trait's contract); the transmutes are
        // between types of the same size and layout (sixteen `f32`s); `out` has three lines
        // (the trait's contract), so the stores are in bounds.
        unsafe {
            let [x, y, z] = [v.x, v.y, v.z].map(|c| opaque(std::mem::transmute::<L, __m512>(c)));
            debug_assert!(out.len() >= 3);
            let o = out.as_mut_ptr().cast::<f32>();
            for (q, r) in interleaved(x, y, z).into_iter().enumerate() {
                _mm512_store_ps(o.add(W * q), r);
            }
        }
    }
}

/// Loads with AVX-512's `vgatherdps`, sixteen lanes per instruction, forces and normals in
/// [`Layout::Blocks`]: the AVX-512 kernels before the gather-free [`Avx512`], kept for the
/// cores whose gathers are quick (the Intel hosts of BENCHMARKS.md ran the step at 87–110×
/// the app's speed on them); needs AVX-512F only.
#[cfg(target_arch = "x86_64")]
pub struct Avx512Gather;

#[cfg(target_arch = "x86_64")]
// SAFETY: as for `Avx2`, on a CPU with AVX-512F.
unsafe impl Loads for Avx512Gather {
    const LAYOUT: Layout = Layout::Blocks;
    #[inline(always)]
    unsafe fn vec3s(src: &[Vec3], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&o| (o as usize) + 2 < 3 * src.len()));
        // SAFETY: every offset is in bounds (the trait's contract, checked above in debug
        // builds), so each gathered address lies inside `src`; the caller has the CPU
        // feature these instructions need (the trait's contract); the transmutes are between
        // types of the same size and layout (sixteen `f32`s).
        unsafe {
            let i3 = _mm512_loadu_si512(at.as_ptr().cast());
            let base = src.as_ptr().cast::<f32>();
            V {
                x: std::mem::transmute::<__m512, L>(_mm512_i32gather_ps::<4>(i3, base)),
                y: std::mem::transmute::<__m512, L>(_mm512_i32gather_ps::<4>(i3, base.add(1))),
                z: std::mem::transmute::<__m512, L>(_mm512_i32gather_ps::<4>(i3, base.add(2))),
            }
        }
    }
    #[inline(always)]
    unsafe fn flat(src: &[f32], at: &[u32; W]) -> V {
        use std::arch::x86_64::*;
        debug_assert!(at.iter().all(|&i| (i as usize) + 2 * W < src.len()));
        // SAFETY: as in `vec3s`.
        unsafe {
            let i = _mm512_loadu_si512(at.as_ptr().cast());
            let base = src.as_ptr();
            V {
                x: std::mem::transmute::<__m512, L>(_mm512_i32gather_ps::<4>(i, base)),
                y: std::mem::transmute::<__m512, L>(_mm512_i32gather_ps::<4>(i, base.add(W))),
                z: std::mem::transmute::<__m512, L>(_mm512_i32gather_ps::<4>(i, base.add(2 * W))),
            }
        }
    }
    #[inline(always)]
    unsafe fn store(v: V, out: &mut [Line]) {
        store_blocks(v, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{atan2_f32, f32x};
    use crate::reference::{CREASE_GUARD, FACE_GUARD};

    use crate::test_rng::Rng;

    trait Draw {
        fn u(&mut self) -> f32;
        fn f(&mut self) -> f32;
        fn v(&mut self) -> Vec3;
    }

    impl Draw for Rng {
        fn u(&mut self) -> f32 {
            self.unit() as f32
        }
        fn f(&mut self) -> f32 {
            2.0 * self.u() - 1.0
        }
        fn v(&mut self) -> Vec3 {
            Vec3::new(self.f(), self.f(), self.f())
        }
    }

    fn lanes3(v: [Vec3; W]) -> V {
        V {
            x: L(v.map(|p| p.x)),
            y: L(v.map(|p| p.y)),
            z: L(v.map(|p| p.z)),
        }
    }

    fn same(a: Vec3, b: Vec3) -> bool {
        a.to_array()
            .iter()
            .zip(b.to_array())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// Eight kinds of triangle per chunk: random, tiny, collinear (zero area), two coincident
    /// corners, a side just under and just over the guard, needle, and scaled huge.
    fn triangle(r: &mut Rng, kind: usize) -> [Vec3; 3] {
        let (a, b, c) = (r.v(), r.v(), r.v());
        match kind {
            0 => [a, b, c],
            1 => [a, a + (b - a) * 1e-3, a + (c - a) * 1e-3],
            2 => [a, b, a + (b - a) * 0.25],
            3 => [a, a, c],
            4 => [a, a + Vec3::X * FACE_GUARD * 0.5, c],
            5 => [a, a + Vec3::X * FACE_GUARD * 2.0, c],
            6 => [a, b, b + (c - b) * 1e-6],
            _ => [a * 1e3, b * 1e3, c * 1e3],
        }
    }

    /// Every lane is bit for bit the scalar function: the tolerance is zero because the lanes
    /// do the same IEEE operations in the same order.
    #[test]
    fn face_lanes_are_the_scalar_face_function() {
        let mut r = Rng(0x5eed);
        for round in 0..500 {
            let tris: [[Vec3; 3]; W] = std::array::from_fn(|l| triangle(&mut r, (l + round) % 8));
            let rest: [[f32; 3]; W] = std::array::from_fn(|_| [r.u() * 3.0, r.u(), r.u()]);
            let k = 0.2 + r.u();
            let (n, f) = face_angle_forces(
                lanes3(tris.map(|t| t[0])),
                lanes3(tris.map(|t| t[1])),
                lanes3(tris.map(|t| t[2])),
                [0, 1, 2].map(|j| L(rest.map(|r| r[j]))),
                L::splat(k),
                FACE_GUARD,
            );
            for l in 0..W {
                let [a, b, c] = tris[l];
                let (sn, sf) = f32x::face_angle_forces(a, b, c, rest[l], k, FACE_GUARD);
                assert!(
                    same(n.lane(l), sn),
                    "normal, lane {l}: {:?} {sn:?}",
                    n.lane(l)
                );
                for j in 0..3 {
                    assert!(
                        same(f[j].lane(l), sf[j]),
                        "force {j}, lane {l}, round {round}"
                    );
                }
            }
        }
    }

    /// Creases of every kind: random folds from −179° to 179° (θ unwrapping across ±π
    /// included), a collapsed crease, a wing on the crease line, and a tiny crease.
    #[test]
    fn crease_lanes_are_the_scalar_crease_step() {
        let mut r = Rng(0xc0ffee);
        for round in 0..500 {
            let mut cases = [[Vec3::ZERO; 4]; W];
            let mut normals = [(Vec3::ZERO, Vec3::ZERO); W];
            let mut theta = [0.0f32; W];
            for l in 0..W {
                let fold = r.f() * 3.12;
                let (p3, p4) = (r.v(), r.v());
                let up = (p4 - p3).any_orthonormal_vector();
                let side = (p4 - p3).normalize().cross(up);
                let wing =
                    |s: f32, a: f32| p3 + (p4 - p3) * s + (up * a.cos() + side * a.sin()) * 0.5;
                let mut p = [
                    wing(0.3, fold / 2.0),
                    wing(0.6, std::f32::consts::PI - fold / 2.0),
                    p3,
                    p4,
                ];
                match (l + round) % 8 {
                    5 => p[3] = p[2],
                    6 => p[0] = p[2] + (p[3] - p[2]) * 0.5,
                    7 => p[3] = p[2] + (p[3] - p[2]) * 1e-7,
                    _ => {}
                }
                cases[l] = p;
                normals[l] = (
                    f32x::face_normal(p[2], p[3], p[0]),
                    f32x::face_normal(p[3], p[2], p[1]),
                );
                // The last θ near the new one, or a turn away (the unwrap must add 2π).
                theta[l] = fold
                    + if round % 3 == 0 {
                        6.2 * r.f().signum()
                    } else {
                        0.1 * r.f()
                    };
            }
            let (k, target) = (0.7 + r.u(), r.f() * 3.0);
            let (new_theta, f, ok) = crease_forces(
                [0, 1, 2, 3].map(|j| lanes3(cases.map(|c| c[j]))),
                lanes3(normals.map(|n| n.0)),
                lanes3(normals.map(|n| n.1)),
                L::splat(k),
                L::splat(target),
                L(theta),
                CREASE_GUARD,
            );
            for l in 0..W {
                let mut th = theta[l];
                let s = f32x::crease_step(
                    cases[l],
                    normals[l].0,
                    normals[l].1,
                    k,
                    target,
                    &mut th,
                    CREASE_GUARD,
                );
                assert_eq!(
                    new_theta.0[l].to_bits(),
                    th.to_bits(),
                    "θ, lane {l}, round {round}"
                );
                assert_eq!(ok.0[l] != 0, s.is_some(), "guard, lane {l}, round {round}");
                let s = s.unwrap_or([Vec3::ZERO; 4]);
                for j in 0..4 {
                    assert!(
                        same(f[j].lane(l), s[j]),
                        "force {j}, lane {l}, round {round}"
                    );
                }
            }
        }
    }

    #[test]
    fn bar_lanes_are_the_scalar_bar_force() {
        let mut r = Rng(42);
        for round in 0..500 {
            let ends: [[Vec3; 4]; W] = std::array::from_fn(|l| {
                let p = r.v();
                let q = if (l + round) % 8 == 7 { p } else { r.v() };
                [p, q, r.v(), r.v()]
            });
            let (rest, k, c) = (r.u() + 0.1, 10.0 + r.u(), r.u());
            let f = bar_force(
                lanes3(ends.map(|e| e[0])),
                lanes3(ends.map(|e| e[1])),
                lanes3(ends.map(|e| e[2])),
                lanes3(ends.map(|e| e[3])),
                L::splat(rest),
                L::splat(k),
                L::splat(c),
            );
            for (l, [p, q, v, w]) in ends.into_iter().enumerate() {
                let s = f32x::axial_force(p, q, rest, k) + f32x::damping_force(v, w, c);
                assert!(same(f.lane(l), s), "lane {l}, round {round}");
            }
        }
    }

    #[test]
    fn atan2_lanes_are_the_scalar_atan2() {
        let mut r = Rng(9);
        let special = [
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            1e-30,
            -1e-30,
            1e30,
            f32::MIN_POSITIVE,
        ];
        for round in 0..2000 {
            let (y, x): ([f32; W], [f32; W]) = if round < 64 {
                // Every pair of special values, signed zeros included.
                (
                    std::array::from_fn(|i| special[(i + round) % 8]),
                    std::array::from_fn(|i| special[(i + round / 8) % 8]),
                )
            } else {
                let e = |r: &mut Rng| r.f() * 10f32.powf(r.f() * 6.0);
                (
                    std::array::from_fn(|_| e(&mut r)),
                    std::array::from_fn(|_| e(&mut r)),
                )
            };
            let a = atan2(L(y), L(x));
            for l in 0..W {
                assert_eq!(
                    a.0[l].to_bits(),
                    atan2_f32(y[l], x[l]).to_bits(),
                    "atan2({}, {})",
                    y[l],
                    x[l]
                );
            }
        }
    }

    /// What [`loads_of`] returns: the positions, the flat loads and their offsets, the
    /// stored lines of `v`, the rows' sum.
    type Got = (V, V, [u32; W], Vec<Line>, V);

    /// What `G` loads at `at` from `pts` and from `floats` (seen as lines of its layout:
    /// block `at[i]`, lane `at[i] % W`), and how it stores `v`.
    ///
    /// # Safety
    /// `G` may be used on this CPU; `floats` holds 100 blocks of three lines and more (the
    /// last lane's 16-byte load stays inside).
    #[inline(always)]
    unsafe fn loads_of<G: Loads>(pts: &[Vec3], floats: &[f32], at: &[u32; W], v: V) -> Got {
        let lay = G::LAYOUT;
        let flat_at =
            at.map(|i| (i as usize * lay.lines() * W + lay.lane_offset(i as usize % W)) as u32);
        let mut out = vec![Line::ZERO; lay.lines()];
        let rows = [flat_at, at.map(|i| flat_at[i as usize % W]), flat_at];
        // SAFETY: the caller's promises; every index is in bounds.
        unsafe {
            G::store(v, &mut out);
            let sum = G::sum_rows(floats, &rows);
            (
                // Positions are loaded by their float offsets.
                G::vec3s(pts, &at.map(|i| 3 * i)),
                G::flat(floats, &flat_at),
                flat_at,
                out,
                sum,
            )
        }
    }

    /// `$name`: [`loads_of`] for `$g`, compiled with the CPU features `$features` (the
    /// caller checks that the CPU has them).
    macro_rules! loads_with {
        ($name:ident, $features:literal, $g:ty) => {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = $features)]
            unsafe fn $name(p: &[Vec3], f: &[f32], at: &[u32; W], v: V) -> Got {
                // SAFETY: the caller checked the features and passes what `loads_of` needs.
                unsafe { loads_of::<$g>(p, f, at, v) }
            }
        };
    }
    loads_with!(avx2_loads, "avx2", Avx2);
    loads_with!(avx2_free_loads, "avx2", Avx2Free);
    loads_with!(avx512_gather_loads, "avx512f", Avx512Gather);
    loads_with!(avx512_loads, "avx512f,avx512vl", Avx512);

    #[test]
    fn every_way_of_loading_and_storing_gives_the_same_vectors() {
        let mut r = Rng(3);
        // A hundred positions and the padding element the solver's arrays end with.
        let pts: Vec<Vec3> = (0..101).map(|_| r.v()).collect();
        let floats: Vec<f32> = (0..100 * 4 * W).map(|_| r.f()).collect();
        for round in 0..100 {
            // The first round has the last position and the first among its lanes: the
            // AVX-512 loads must read neither past the end nor before the start.
            let at: [u32; W] = std::array::from_fn(|l| match (round, l) {
                (0, 0) | (0, 7) | (0, 15) => 99,
                (0, 1) | (0, 12) => 0,
                _ => (r.u() * 99.0) as u32,
            });
            let v = V {
                x: L(std::array::from_fn(|_| r.f())),
                y: L(std::array::from_fn(|_| r.f())),
                z: L(std::array::from_fn(|_| r.f())),
            };
            let check = |name: &str, lay: Layout, got: Got| {
                let (pos, flat, flat_at, stored, sum) = got;
                let stored: Vec<f32> = stored.iter().flat_map(|l| l.0).collect();
                let (o, s) = (|l: usize| lay.lane_offset(l), lay.stride());
                for l in 0..W {
                    assert_eq!(
                        pos.lane(l),
                        pts[at[l] as usize],
                        "{name} position, lane {l}"
                    );
                    let f = flat_at[l] as usize;
                    let want = Vec3::new(floats[f], floats[f + s], floats[f + 2 * s]);
                    assert_eq!(flat.lane(l), want, "{name} flat load, lane {l}");
                    let back = Vec3::new(stored[o(l)], stored[o(l) + s], stored[o(l) + 2 * s]);
                    assert_eq!(back, v.lane(l), "{name} store, lane {l}");
                    // The rows' sum: lane l's vector, lane (at[l] % W)'s, lane l's again, in
                    // that order from zero.
                    let w = |f: usize| Vec3::new(floats[f], floats[f + s], floats[f + 2 * s]);
                    let other = w(flat_at[at[l] as usize % W] as usize);
                    assert_eq!(
                        sum.lane(l),
                        Vec3::ZERO + want + other + want,
                        "{name} sum, lane {l}"
                    );
                }
            };
            // SAFETY: scalar loads run anywhere; the buffers are as `loads_of` needs.
            check("portable", Scalar::LAYOUT, unsafe {
                loads_of::<Scalar>(&pts, &floats, &at, v)
            });
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2.
                check("avx2", Avx2::LAYOUT, unsafe {
                    avx2_loads(&pts, &floats, &at, v)
                });
                // SAFETY: the CPU has AVX2.
                let got = unsafe { avx2_free_loads(&pts, &floats, &at, v) };
                check("avx2-free", Avx2Free::LAYOUT, got);
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has AVX-512F.
                let got = unsafe { avx512_gather_loads(&pts, &floats, &at, v) };
                check("avx512-gather", Avx512Gather::LAYOUT, got);
            }
            #[cfg(target_arch = "x86_64")]
            if crate::Kernels::Avx512.resolve() == crate::Kernels::Avx512 {
                // SAFETY: the CPU has AVX-512F and VL.
                check("avx512", Avx512::LAYOUT, unsafe {
                    avx512_loads(&pts, &floats, &at, v)
                });
            }
        }
    }
}
