//! The solver's kernels on [`W`] elements at once: the twins of [`crate::math::f32x`]'s face,
//! crease and bar functions, written on lane arrays ([`L`], [`V`]) so the compiler turns each
//! operation into one vector instruction (SSE on any x86-64, AVX2 where the CPU has it, NEON on
//! aarch64).
//!
//! Every lane does exactly the IEEE operations of the scalar function, in the same order, and
//! the scalar function's branches become selects ([`L::select`]): so a lane's result is
//! bit-identical to the scalar function's, whatever the vector width (the tests check this on
//! random and degenerate triangles and creases). Lanes past the end of a chunk are fed copies of
//! a real element and their results dropped.

use glam::Vec3;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes per chunk: eight `f32`, one AVX2 register (two SSE or NEON registers).
pub const W: usize = 8;

/// [`W`] lanes of `f32`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct L(pub [f32; W]);

/// [`W`] lanes of a condition: all bits set (true) or clear (false) per lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(C, align(32))]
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
    /// Gathers `src[idx[i]]` into lane `i`.
    #[inline(always)]
    pub fn gather(src: &[f32], idx: &[usize; W]) -> L {
        let mut r = [0.0f32; W];
        for i in 0..W {
            r[i] = src[idx[i]];
        }
        L(r)
    }
    /// Gathers `src[idx[i]][j]` into lane `i`.
    #[inline(always)]
    pub fn gather_of<const K: usize>(src: &[[f32; K]], idx: &[usize; W], j: usize) -> L {
        let mut r = [0.0f32; W];
        for i in 0..W {
            r[i] = src[idx[i]][j];
        }
        L(r)
    }
}

impl M {
    /// Per lane, `m` where `self` is true, else false.
    #[inline(always)]
    pub fn and(self, m: M) -> M {
        self & m
    }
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

impl V {
    /// Every lane zero.
    pub const ZERO: V = V {
        x: L::splat(0.0),
        y: L::splat(0.0),
        z: L::splat(0.0),
    };
    /// Gathers `src[idx[i]]` into lane `i`.
    #[inline(always)]
    pub fn gather(src: &[Vec3], idx: &[usize; W]) -> V {
        let (mut x, mut y, mut z) = ([0.0f32; W], [0.0f32; W], [0.0f32; W]);
        for i in 0..W {
            let p = src[idx[i]];
            x[i] = p.x;
            y[i] = p.y;
            z[i] = p.z;
        }
        V {
            x: L(x),
            y: L(y),
            z: L(z),
        }
    }
    /// Gathers `src[idx[i][j]]` into lane `i`: corner `j` of element `idx[i]`.
    #[inline(always)]
    pub fn gather_of<const K: usize>(src: &[Vec3], elems: &[[u32; K]], idx: &[usize; W], j: usize) -> V {
        let (mut x, mut y, mut z) = ([0.0f32; W], [0.0f32; W], [0.0f32; W]);
        for i in 0..W {
            let p = src[elems[idx[i]][j] as usize];
            x[i] = p.x;
            y[i] = p.y;
            z[i] = p.z;
        }
        V {
            x: L(x),
            y: L(y),
            z: L(z),
        }
    }
    /// Gathers, into lane `i`, the vector whose x is at `src[at[idx[i]][j]]` (y and z [`W`]
    /// and 2[`W`] floats on: a block of [`V`]s seen as floats).
    #[inline(always)]
    pub fn gather_flat<const K: usize>(
        src: &[f32],
        at: &[[u32; K]],
        idx: &[usize; W],
        j: usize,
    ) -> V {
        let (mut x, mut y, mut z) = ([0.0f32; W], [0.0f32; W], [0.0f32; W]);
        for i in 0..W {
            let o = at[idx[i]][j] as usize;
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
    let t = num / den;
    let z = t * t;
    let p = (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1)
        * z
        * t
        + t;
    let r = base + p;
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

/// [`crate::solver::crease_forces`] on every lane, from the four node positions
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

/// [`crate::solver::bar_force`] on every lane: axial plus damping force on each bar's first
/// node from its two ends' positions and velocities.
#[inline(always)]
pub fn bar_force(pi: V, pj: V, vi: V, vj: V, rest: L, k: L, c: L) -> V {
    let d = pj - pi;
    let l = d.length();
    let axial = V::select(l.eq(L::splat(0.0)), V::ZERO, d * (k * (l - rest) / l));
    axial + (vj - vi) * c
}
