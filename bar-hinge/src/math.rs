//! The constraint math as pure functions, in `f64` ([`f64x`]) for tests and analysis and in
//! `f32` ([`f32x`]) for the solver: one macro writes both from the same text, so what the
//! finite-difference tests prove of the one holds for the other.
//!
//! Conventions (METHOD.md §2): a crease runs from p3 to p4; face 1 is the triangle on the
//! left of p3→p4 (it runs p3→p4 counter-clockwise) with wing node p1, face 2 the other with
//! wing p2. The fold angle θ is 0 flat, positive for a valley (the faces' front sides, where
//! their normals point, come together), in (−π, π] before unwrapping.

macro_rules! math_impl {
    ($modname:ident, $f:ty, $V:ty, $atan2:path, $doc:expr) => {
        #[doc = $doc]
        pub mod $modname {
            use glam::*;

            /// Vector type of this precision.
            pub type V = $V;

            /// The atan2 of this precision (see [`crate::math::atan2_f32`] for `f32`).
            #[inline]
            pub fn atan2(y: $f, x: $f) -> $f {
                $atan2(y, x)
            }

            /// Unit normal of triangle (a, b, c), counter-clockwise seen from its front.
            /// Returns zero for a degenerate triangle.
            #[inline]
            pub fn face_normal(a: V, b: V, c: V) -> V {
                (b - a).cross(c - a).normalize_or_zero()
            }

            /// The fold angle from the two face normals and the unit crease direction ê (p3→p4):
            /// `atan2(dot(cross(n1, ê), n2), dot(n1, n2))`.
            #[inline]
            pub fn fold_angle(n1: V, n2: V, e: V) -> $f {
                let x = n1.dot(n2).clamp(-1.0, 1.0);
                let y = n1.cross(e).dot(n2);
                atan2(y, x)
            }

            /// Unwraps a new raw angle (in (−π, π]) against the previous step's θ: adds or
            /// subtracts 2π when the jump exceeds 5 rad, once, exactly as Origami Simulator
            /// does (a threshold of π would change results on patterns such as the crane).
            #[inline]
            pub fn unwrap(raw: $f, previous: $f) -> $f {
                let tau = 2.0 * (std::f64::consts::PI as $f);
                let mut diff = raw - previous;
                if diff < -5.0 {
                    diff += tau;
                } else if diff > 5.0 {
                    diff -= tau;
                }
                previous + diff
            }

            /// θ of a crease from the four node positions (p1, p2 wings; p3→p4 the crease).
            pub fn fold_angle_of(p1: V, p2: V, p3: V, p4: V) -> $f {
                let n1 = face_normal(p3, p4, p1);
                let n2 = face_normal(p4, p3, p2);
                fold_angle(n1, n2, (p4 - p3).normalize_or_zero())
            }

            /// The crease p3→p4's unit direction ê and 1/length, or `None` when it is shorter
            /// than `guard` (the crease is then skipped for that step, as Origami Simulator does
            /// with guard 1e-6).
            #[inline]
            pub fn crease_axis(p3: V, p4: V, guard: $f) -> Option<(V, $f)> {
                let e = p4 - p3;
                let len = e.length();
                if len < guard {
                    return None;
                }
                let inv = 1.0 / len;
                Some((e * inv, inv))
            }

            /// Lever arms h1, h2 of the wings over the crease line and their projections t1,
            /// t2 onto it (0 at p3, 1 at p4), from [`crease_axis`]; `None` when a lever arm is
            /// below `guard`. h is |ê × v| rather than sqrt(|v|² − (ê·v)²): no cancellation on
            /// skinny wings, where f32 rounding (and a GPU's fused multiply-adds) would decide it.
            #[inline]
            pub fn lever_arms(
                p1: V,
                p2: V,
                p3: V,
                (eh, inv): (V, $f),
                guard: $f,
            ) -> Option<[$f; 4]> {
                let (v1, v2) = (p1 - p3, p2 - p3);
                let h1 = eh.cross(v1).length();
                let h2 = eh.cross(v2).length();
                if h1 < guard || h2 < guard {
                    return None;
                }
                Some([h1, h2, eh.dot(v1) * inv, eh.dot(v2) * inv])
            }

            /// Crease geometry `[h1, h2, t1, t2]` from the four positions: [`crease_axis`] then
            /// [`lever_arms`].
            #[inline]
            pub fn crease_geometry(p1: V, p2: V, p3: V, p4: V, guard: $f) -> Option<[$f; 4]> {
                lever_arms(p1, p2, p3, crease_axis(p3, p4, guard)?, guard)
            }

            /// ∂θ/∂p for the four nodes (equations 3–6 of the paper), from the normals and
            /// the crease geometry `[h1, h2, t1, t2]`.
            #[inline]
            pub fn fold_angle_gradient(n1: V, n2: V, geo: [$f; 4]) -> [V; 4] {
                let [h1, h2, t1, t2] = geo;
                let g1 = n1 / h1;
                let g2 = n2 / h2;
                [
                    g1,
                    g2,
                    -(g1 * (1.0 - t1) + g2 * (1.0 - t2)),
                    -(g1 * t1 + g2 * t2),
                ]
            }

            /// One crease's step from its nodes `[p1, p2, p3, p4]` and its faces' unit
            /// normals: updates the unwrapped θ and returns `k (target − θ) ∂θ/∂p` on the four
            /// nodes, or `None` when a guard skips it (θ is then left as it was if the crease
            /// itself is shorter than `guard`; it still follows the faces if only a lever arm
            /// is too short to push on).
            #[inline]
            pub fn crease_step(
                p: [V; 4],
                n1: V,
                n2: V,
                k: $f,
                target: $f,
                theta: &mut $f,
                guard: $f,
            ) -> Option<[V; 4]> {
                let [p1, p2, p3, p4] = p;
                let axis = crease_axis(p3, p4, guard)?;
                *theta = unwrap(fold_angle(n1, n2, axis.0), *theta);
                let g = fold_angle_gradient(n1, n2, lever_arms(p1, p2, p3, axis, guard)?);
                let mag = k * (target - *theta);
                Some(g.map(|x| x * mag))
            }

            /// The interior angle at `a` of triangle (a, b, c).
            #[inline]
            pub fn corner_angle(a: V, b: V, c: V) -> $f {
                let u = b - a;
                let v = c - a;
                atan2(u.cross(v).length(), u.dot(v))
            }

            /// The three interior angles of triangle (a, b, c), at a, b and c. The sine side
            /// of every corner's atan2 is twice the area, computed once.
            #[inline]
            pub fn face_angles(a: V, b: V, c: V) -> [$f; 3] {
                let (d0, d1, d2) = (b - a, c - b, a - c);
                let twice_area = d0.cross(-d2).length();
                [
                    atan2(twice_area, -d0.dot(d2)),
                    atan2(twice_area, -d1.dot(d0)),
                    atan2(twice_area, -d2.dot(d1)),
                ]
            }

            /// Triangle (a, b, c)'s unit normal and the face-angle forces
            /// `−k (α − α0) ∂α/∂p`, summed over its three angles, on a, b and c.
            ///
            /// The same as three [`corner_angle_gradient`] terms, with what the corners share
            /// computed once: with edges d0 = b − a, d1 = c − b, d2 = a − c and
            /// w_i = n × d_i / |d_i|², the angle gradients are combinations of the w_i, so
            /// F_a = w0 (s_a − s_b) + w2 (s_a − s_c) and cyclically, s = k (α0 − α). A
            /// corner with a side shorter than `guard` is skipped (its s is 0), as in
            /// Origami Simulator.
            #[inline]
            pub fn face_angle_forces(
                a: V,
                b: V,
                c: V,
                rest: [$f; 3],
                k: $f,
                guard: $f,
            ) -> (V, [V; 3]) {
                let (d0, d1, d2) = (b - a, c - b, a - c);
                let raw = d0.cross(-d2);
                let twice_area = raw.length();
                if twice_area == 0.0 {
                    return (V::ZERO, [V::ZERO; 3]);
                }
                let n = raw / twice_area;
                let g2 = guard * guard;
                let (l0, l1, l2) = (
                    d0.length_squared(),
                    d1.length_squared(),
                    d2.length_squared(),
                );
                let w = |d: V, l: $f| if l < g2 { V::ZERO } else { n.cross(d) / l };
                let (w0, w1, w2) = (w(d0, l0), w(d1, l1), w(d2, l2));
                let s = |rest: $f, dot: $f, ok: bool| {
                    if ok {
                        k * (rest - atan2(twice_area, dot))
                    } else {
                        0.0
                    }
                };
                let sa = s(rest[0], -d0.dot(d2), l0 >= g2 && l2 >= g2);
                let sb = s(rest[1], -d1.dot(d0), l1 >= g2 && l0 >= g2);
                let sc = s(rest[2], -d2.dot(d1), l2 >= g2 && l1 >= g2);
                (
                    n,
                    [
                        w0 * (sa - sb) + w2 * (sa - sc),
                        w0 * (sb - sa) + w1 * (sb - sc),
                        w2 * (sc - sa) + w1 * (sc - sb),
                    ],
                )
            }

            /// ∂α/∂p of the angle at `a` of triangle (a, b, c) with unit normal `n`
            /// (counter-clockwise), for the nodes a, b and c. `None` when a side at `a` is
            /// shorter than `guard` (Origami Simulator skips the term, guard 1e-7).
            #[inline]
            pub fn corner_angle_gradient(a: V, b: V, c: V, n: V, guard: $f) -> Option<[V; 3]> {
                let u = b - a;
                let v = c - a;
                let lu2 = u.length_squared();
                let lv2 = v.length_squared();
                if lu2 < guard * guard || lv2 < guard * guard {
                    return None;
                }
                let gb = -n.cross(u) / lu2;
                let gc = n.cross(v) / lv2;
                Some([-(gb + gc), gb, gc])
            }

            /// The axial (bar) force on node p from its neighbour q: `k (l − l0) l̂`, l̂ the
            /// unit vector p→q (a stretched bar pulls p towards q).
            #[inline]
            pub fn axial_force(p: V, q: V, rest: $f, k: $f) -> V {
                let d = q - p;
                let l = d.length();
                if l == 0.0 {
                    return V::ZERO;
                }
                d * (k * (l - rest) / l)
            }

            /// Viscous damping on a node from a neighbour: `c (v_neighbour − v)`.
            #[inline]
            pub fn damping_force(v: V, v_neighbour: V, c: $f) -> V {
                (v_neighbour - v) * c
            }

            /// Bar stiffness `EA / l0`.
            #[inline]
            pub fn axial_stiffness(ea: $f, rest: $f) -> $f {
                ea / rest
            }

            /// Damping coefficient `2 ζ sqrt(k m)`, mass 1.
            #[inline]
            pub fn damping_coefficient(zeta: $f, k: $f) -> $f {
                2.0 * zeta * k.sqrt()
            }

            /// Energy of a bar: `½ k (l − l0)²`.
            #[inline]
            pub fn bar_energy(p: V, q: V, rest: $f, k: $f) -> $f {
                let s = (q - p).length() - rest;
                0.5 * k * s * s
            }
        }
    };
}

fn atan2_f64(y: f64, x: f64) -> f64 {
    y.atan2(x)
}

/// atan t for |t| ≤ tan(π/8): the odd minimax polynomial of Cephes' `atanf`, for `f32` and for
/// lanes of it ([`crate::lanes::L`]) with the same operations in the same order.
#[inline(always)]
pub fn atan_poly<T>(t: T) -> T
where
    T: Copy + std::ops::Mul<Output = T> + std::ops::Add<Output = T>,
    T: std::ops::Sub<f32, Output = T> + std::ops::Add<f32, Output = T>,
    f32: std::ops::Mul<T, Output = T>,
{
    let z = t * t;
    (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * t + t
}

/// atan2 in `f32` without a libm call: reduce to an argument in [0, tan(π/8)] (octant
/// symmetries and `atan a = π/4 + atan((a − 1)/(a + 1))`), then the odd minimax polynomial of
/// Cephes' `atanf` (relative error about 2e-7, the precision of `f32` itself). The solver
/// calls it four times per face and once per crease each step; glibc's `atanf` took 40 % of
/// the step's time.
#[inline]
pub fn atan2_f32(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (lo, hi) = if swap { (ax, ay) } else { (ay, ax) };
    if hi == 0.0 {
        return if x.is_sign_negative() {
            PI.copysign(y)
        } else {
            0.0f32.copysign(y)
        };
    }
    // atan(lo/hi), reduced with atan a = π/4 + atan((a − 1)/(a + 1)) when a > tan(π/8);
    // (a − 1)/(a + 1) = (lo − hi)/(lo + hi), so one division either way. Selects, not
    // branches: the octant is data-dependent and would mispredict.
    let big = lo > 0.414_213_57 * hi;
    let num = if big { lo - hi } else { lo };
    let den = if big { lo + hi } else { hi };
    let base = if big { FRAC_PI_4 } else { 0.0 };
    let r = base + atan_poly(num / den);
    let r = if swap { FRAC_PI_2 - r } else { r };
    let r = if x < 0.0 { PI - r } else { r };
    r.copysign(y)
}

math_impl!(
    f64x,
    f64,
    DVec3,
    crate::math::atan2_f64,
    "The constraint math in `f64`."
);
math_impl!(
    f32x,
    f32,
    Vec3,
    crate::math::atan2_f32,
    "The constraint math in `f32`, as the solvers run it."
);

#[cfg(test)]
mod tests {
    use super::f64x::*;
    use glam::DVec3;

    use crate::test_rng::Rng;

    trait Draw {
        fn f(&mut self) -> f64;
        fn v(&mut self, s: f64) -> DVec3;
    }

    impl Draw for Rng {
        fn f(&mut self) -> f64 {
            self.unit()
        }
        fn v(&mut self, s: f64) -> DVec3 {
            DVec3::new(self.f() - 0.5, self.f() - 0.5, self.f() - 0.5) * s
        }
    }

    /// Central difference of a scalar function of one node's position.
    fn grad_fd(f: &dyn Fn(DVec3) -> f64, p: DVec3, h: f64) -> DVec3 {
        let mut g = DVec3::ZERO;
        for k in 0..3 {
            let mut e = DVec3::ZERO;
            e[k] = h;
            g[k] = (f(p + e) - f(p - e)) / (2.0 * h);
        }
        g
    }

    fn rel_err(a: DVec3, b: DVec3) -> f64 {
        (a - b).length() / b.length().max(a.length()).max(1e-12)
    }

    /// Random crease configurations: a flat hinge opened to a random fold angle in
    /// (−179°, 179°), randomly rotated, with random in-plane wing positions and noise.
    fn random_crease(r: &mut Rng, fold: f64) -> [DVec3; 4] {
        let p3 = DVec3::ZERO;
        let p4 = DVec3::new(1.0 + r.f(), 0.0, 0.0);
        let w1 = DVec3::new(r.f() * 1.4 - 0.2, 0.3 + r.f(), 0.0);
        let w2 = DVec3::new(r.f() * 1.4 - 0.2, -(0.3 + r.f()), 0.0);
        // Rotate wing 1 about the x axis by +fold/2 and wing 2 by −fold/2: a valley of `fold`
        // brings both up (+z).
        let rot = |p: DVec3, a: f64| {
            DVec3::new(
                p.x,
                p.y * a.cos() - p.z * a.sin(),
                p.y * a.sin() + p.z * a.cos(),
            )
        };
        let p1 = rot(w1, fold / 2.0);
        let p2 = rot(w2, -fold / 2.0);
        let q = glam::DQuat::from_axis_angle(r.v(1.0).normalize(), r.f() * 6.0);
        let t = r.v(3.0);
        [p1, p2, p3, p4].map(|p| q * p + t)
    }

    #[test]
    fn fold_angle_sign_and_value() {
        let mut r = Rng(7);
        for fold_deg in [
            -179.0f64, -120.0, -45.0, -1.0, 0.0, 1.0, 30.0, 90.0, 150.0, 179.0,
        ] {
            let [p1, p2, p3, p4] = random_crease(&mut r, fold_deg.to_radians());
            let th = fold_angle_of(p1, p2, p3, p4).to_degrees();
            assert!((th - fold_deg).abs() < 1e-9, "{fold_deg}: got {th}");
        }
    }

    #[test]
    fn fold_angle_gradient_matches_finite_differences() {
        let mut r = Rng(42);
        for i in 0..400 {
            // Folds spread over (−178°, 178°), beyond 90° and near 180° included.
            let fold = (r.f() * 2.0 - 1.0) * 178f64.to_radians();
            let mut p = random_crease(&mut r, fold);
            for x in p.iter_mut() {
                *x += r.v(0.05);
            }
            let n1 = face_normal(p[2], p[3], p[0]);
            let n2 = face_normal(p[3], p[2], p[1]);
            let geo = crease_geometry(p[0], p[1], p[2], p[3], 1e-6).unwrap();
            let g = fold_angle_gradient(n1, n2, geo);
            let th0 = fold_angle_of(p[0], p[1], p[2], p[3]);
            for k in 0..4 {
                let f = |x: DVec3| {
                    let mut q = p;
                    q[k] = x;
                    unwrap(fold_angle_of(q[0], q[1], q[2], q[3]), th0)
                };
                let fd = grad_fd(&f, p[k], 1e-6);
                let e = rel_err(g[k], fd);
                assert!(
                    e < 1e-5,
                    "case {i} node {} fold {:.1}°: {:?} vs fd {:?} ({e})",
                    k + 1,
                    fold.to_degrees(),
                    g[k],
                    fd
                );
            }
        }
    }

    #[test]
    fn corner_angle_gradient_matches_finite_differences() {
        let mut r = Rng(9);
        for i in 0..400 {
            let a = r.v(2.0);
            let b = a + r.v(2.0) + DVec3::new(0.3, 0.0, 0.0);
            let c = a + r.v(2.0) + DVec3::new(0.0, 0.3, 0.0);
            if (b - a).cross(c - a).length() < 0.05 {
                continue;
            }
            let n = face_normal(a, b, c);
            let g = corner_angle_gradient(a, b, c, n, 1e-7).unwrap();
            let pts = [a, b, c];
            for k in 0..3 {
                let f = |x: DVec3| {
                    let mut q = pts;
                    q[k] = x;
                    corner_angle(q[0], q[1], q[2])
                };
                let fd = grad_fd(&f, pts[k], 1e-6);
                let e = rel_err(g[k], fd);
                assert!(e < 1e-5, "case {i} node {k}: {:?} vs {:?} ({e})", g[k], fd);
            }
        }
    }

    #[test]
    fn face_forces_are_minus_the_face_energy_gradient() {
        let mut r = Rng(11);
        for i in 0..300 {
            let a = r.v(2.0);
            let b = a + r.v(2.0) + DVec3::new(0.4, 0.0, 0.0);
            let c = a + r.v(2.0) + DVec3::new(0.0, 0.4, 0.0);
            if (b - a).cross(c - a).length() < 0.05 {
                continue;
            }
            let rest = [r.f() * 1.5 + 0.2, r.f() * 1.5 + 0.2, r.f() * 1.5 + 0.2];
            let k = 0.2 + r.f();
            let energy = |p: [DVec3; 3]| {
                let ang = face_angles(p[0], p[1], p[2]);
                (0..3)
                    .map(|j| 0.5 * k * (ang[j] - rest[j]).powi(2))
                    .sum::<f64>()
            };
            let pts = [a, b, c];
            let (n, f) = face_angle_forces(a, b, c, rest, k, 1e-7);
            assert!((n - face_normal(a, b, c)).length() < 1e-12);
            for j in 0..3 {
                let fd = -grad_fd(
                    &|x| {
                        let mut q = pts;
                        q[j] = x;
                        energy(q)
                    },
                    pts[j],
                    1e-6,
                );
                let e = rel_err(f[j], fd);
                assert!(e < 1e-5, "case {i} node {j}: {:?} vs {:?} ({e})", f[j], fd);
            }
        }
    }

    #[test]
    fn axial_force_is_minus_energy_gradient() {
        let mut r = Rng(3);
        for _ in 0..200 {
            let p = r.v(2.0);
            let q = p + r.v(2.0) + DVec3::new(0.5, 0.0, 0.0);
            let rest = 0.3 + r.f();
            let k = 1.0 + 10.0 * r.f();
            let f = axial_force(p, q, rest, k);
            let fd = -grad_fd(&|x| bar_energy(x, q, rest, k), p, 1e-6);
            assert!(rel_err(f, fd) < 1e-5);
            // Newton's third law.
            let fq = axial_force(q, p, rest, k);
            assert!((f + fq).length() < 1e-12);
        }
    }

    #[test]
    fn damping_is_relative_velocity() {
        let v = DVec3::new(1.0, 2.0, 3.0);
        let w = DVec3::new(-1.0, 0.5, 3.0);
        assert_eq!(damping_force(v, w, 2.0), DVec3::new(-4.0, -3.0, 0.0));
        // Rigid translation is not damped.
        assert_eq!(damping_force(v, v, 2.0), DVec3::ZERO);
        assert!((damping_coefficient(0.45, 20.0) - 0.9 * 20f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn unwrap_follows_past_pi() {
        let pi = std::f64::consts::PI;
        // From 179° a raw reading of −179° is 181°.
        let th = unwrap((-179f64).to_radians(), 179f64.to_radians());
        assert!((th.to_degrees() - 181.0).abs() < 1e-9);
        // Genuine jumps below 5 rad are kept, even past π.
        assert!((unwrap(1.5, -1.5) - 1.5).abs() < 1e-12);
        assert!((unwrap(-2.28, 2.0) + 2.28).abs() < 1e-12);
        // Back from past 180°.
        let th = unwrap(170f64.to_radians(), 181f64.to_radians());
        assert!((th.to_degrees() - 170.0).abs() < 1e-9);
        let _ = pi;
    }

    #[test]
    fn fast_atan2_matches_std() {
        let mut worst = 0.0f64;
        let mut r = Rng(5);
        for i in 0..200_000 {
            let (y, x) = if i < 16 {
                let v = [-1.0f32, -0.0, 0.0, 1.0];
                (v[i / 4], v[i % 4])
            } else {
                (
                    ((r.f() - 0.5) * 10f64.powf(r.f() * 8.0 - 4.0)) as f32,
                    ((r.f() - 0.5) * 10f64.powf(r.f() * 8.0 - 4.0)) as f32,
                )
            };
            let want = (y as f64).atan2(x as f64);
            let got = super::atan2_f32(y, x) as f64;
            // Within 3e-7 rad (a few f32 ulps of π) everywhere, signs and quadrants included.
            let err = (got - want).abs();
            assert!(err < 3e-7, "atan2({y}, {x}) = {got}, want {want}");
            worst = worst.max(err);
        }
        assert!(worst > 0.0);
    }

    #[test]
    fn degenerate_creases_are_guarded() {
        let z = DVec3::ZERO;
        let x = DVec3::X;
        assert!(crease_geometry(DVec3::Y, -DVec3::Y, z, z, 1e-6).is_none());
        assert!(
            crease_geometry(x * 0.5, -DVec3::Y, z, x, 1e-6).is_none(),
            "wing on the crease line"
        );
        assert!(corner_angle_gradient(z, z, x, DVec3::Z, 1e-7).is_none());
    }
}
