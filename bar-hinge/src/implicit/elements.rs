//! The model's energy, element by element, in `f64`: values, analytic gradients (written once
//! over [`Real`]) and Hessians: in closed form for assembly ([`bar_hessian`],
//! [`face_hessian`], [`crease_hessian`]), and by the gradient code run once on
//! [`DualVec`]s, every coordinate seeded at once ([`hessian`]), the reference the closed
//! forms are tested against (equal to about 1e-15 relative; the closed forms are 5–9× faster,
//! criterion group `element_hessians`, 2026-12-21: 0.35–0.41 against 2.1 µs a crease,
//! 0.29–0.36 against 2.5 µs a face). Where asked for, a Hessian is projected to positive
//! semidefinite before assembly.
//!
//! * Bar: `½ k (l − l0)²`, `k = EA / l0`.
//! * Face: `½ k_face Σ (α − α0)²` over its three interior angles.
//! * Crease (driven creases only): `½ k (θ − θ*)²`, θ unwrapped against the last accepted θ,
//!   θ* the target × fold percent, and ∂θ/∂p the paper's equations 3–6.
//!
//! The negative gradients are the explicit solver's forces (bar-hinge's `math::f64x`), which
//! the tests check on random folded states. As in the explicit step, a crease shorter than
//! [`CREASE_GUARD`] or with a wing closer to its line, and a face corner with a side shorter
//! than [`FACE_GUARD`], contribute nothing.

use super::real::{DualVec, Real, DUAL_LANES, V3};
use crate::reference::{CREASE_GUARD as CREASE_GUARD_F32, FACE_GUARD as FACE_GUARD_F32};

/// The crease guard of the explicit step, in `f64`.
pub const CREASE_GUARD: f64 = CREASE_GUARD_F32 as f64;
/// The face-corner guard of the explicit step, in `f64`.
pub const FACE_GUARD: f64 = FACE_GUARD_F32 as f64;

fn normal<T: Real>(a: V3<T>, b: V3<T>, c: V3<T>) -> V3<T> {
    let n = (b - a).cross(c - a);
    let l = n.length();
    if l.value() == 0.0 {
        return V3::zero();
    }
    n.scale(T::of(1.0) / l)
}

/// ∂E/∂p, ∂E/∂q of a bar p–q.
pub fn bar_gradient<T: Real>(p: V3<T>, q: V3<T>, rest: f64, k: f64) -> [V3<T>; 2] {
    let d = q - p;
    let l = d.length();
    if l.value() == 0.0 {
        return [V3::zero(); 2];
    }
    let g = d.scale(T::of(k) * (l - T::of(rest)) / l);
    [-g, g]
}

/// A bar's energy.
pub fn bar_energy(p: [f64; 3], q: [f64; 3], rest: f64, k: f64) -> f64 {
    let s = (V3::<f64>::of(q) - V3::of(p)).length() - rest;
    0.5 * k * s * s
}

/// The interior angle at `a` of triangle (a, b, c).
fn corner<T: Real>(a: V3<T>, b: V3<T>, c: V3<T>) -> T {
    let (u, v) = (b - a, c - a);
    u.cross(v).length().atan2(u.dot(v))
}

/// ∂E/∂(a, b, c) of a face's three angle springs.
pub fn face_gradient<T: Real>(a: V3<T>, b: V3<T>, c: V3<T>, rest: [f64; 3], k: f64) -> [V3<T>; 3] {
    let n = normal(a, b, c);
    let mut g = [V3::zero(); 3];
    if n.value() == [0.0; 3] {
        return g;
    }
    let g2 = FACE_GUARD * FACE_GUARD;
    // Corner i at node i, the triangle walked from it in the same orientation.
    let corners = [(0, 1, 2), (1, 2, 0), (2, 0, 1)];
    let p = [a, b, c];
    for (i, (o, j, l)) in corners.into_iter().enumerate() {
        let (u, v) = (p[j] - p[o], p[l] - p[o]);
        let (lu, lv) = (u.length_squared(), v.length_squared());
        if lu.value() < g2 || lv.value() < g2 {
            continue;
        }
        let s = T::of(k) * (corner(p[o], p[j], p[l]) - T::of(rest[i]));
        let gj = -n.cross(u).scale(T::of(1.0) / lu);
        let gl = n.cross(v).scale(T::of(1.0) / lv);
        g[j] = g[j] + gj.scale(s);
        g[l] = g[l] + gl.scale(s);
        g[o] = g[o] - (gj + gl).scale(s);
    }
    g
}

/// A face's energy.
pub fn face_energy(a: [f64; 3], b: [f64; 3], c: [f64; 3], rest: [f64; 3], k: f64) -> f64 {
    let p = [a, b, c].map(V3::<f64>::of);
    let g2 = FACE_GUARD * FACE_GUARD;
    let mut e = 0.0;
    for (i, (o, j, l)) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)].into_iter().enumerate() {
        let (u, v) = (p[j] - p[o], p[l] - p[o]);
        if u.length_squared() < g2 || v.length_squared() < g2 {
            continue;
        }
        let d = corner(p[o], p[j], p[l]) - rest[i];
        e += 0.5 * k * d * d;
    }
    e
}

/// A crease's unit axis ê (p3→p4), length, face normals and θ unwrapped against `reference`;
/// `None` when the crease is shorter than the guard.
#[allow(clippy::type_complexity)]
fn crease_frame<T: Real>(p: [V3<T>; 4], reference: f64) -> Option<(V3<T>, T, V3<T>, V3<T>, T)> {
    let [p1, p2, p3, p4] = p;
    let e = p4 - p3;
    let len = e.length();
    if len.value() < CREASE_GUARD {
        return None;
    }
    let eh = e.scale(T::of(1.0) / len);
    let (n1, n2) = (normal(p3, p4, p1), normal(p4, p3, p2));
    let raw = n1.cross(eh).dot(n2).atan2(n1.dot(n2));
    let theta = raw + T::of(crate::math::f64x::unwrap(raw.value(), reference) - raw.value());
    Some((eh, len, n1, n2, theta))
}

/// θ of a crease `[p1, p2, p3, p4]` (wings p1, p2; the crease p3→p4) unwrapped against
/// `reference` (Origami Simulator's 5 rad rule), or `None` under the guard.
pub fn crease_theta<T: Real>(p: [V3<T>; 4], reference: f64) -> Option<T> {
    crease_frame(p, reference).map(|f| f.4)
}

/// ∂θ/∂(p1, p2, p3, p4) (the paper's equations 3–6) and θ of a crease, unwrapped against
/// `reference`; `None` under the guards.
pub fn crease_dtheta<T: Real>(p: [V3<T>; 4], reference: f64) -> Option<([V3<T>; 4], T)> {
    let [p1, p2, p3, _] = p;
    let (eh, len, n1, n2, theta) = crease_frame(p, reference)?;
    let (v1, v2) = (p1 - p3, p2 - p3);
    let (h1, h2) = (eh.cross(v1).length(), eh.cross(v2).length());
    if h1.value() < CREASE_GUARD || h2.value() < CREASE_GUARD {
        return None;
    }
    let (t1, t2) = (eh.dot(v1) / len, eh.dot(v2) / len);
    let g1 = n1.scale(T::of(1.0) / h1);
    let g2 = n2.scale(T::of(1.0) / h2);
    let one = T::of(1.0);
    Some((
        [
            g1,
            g2,
            -(g1.scale(one - t1) + g2.scale(one - t2)),
            -(g1.scale(t1) + g2.scale(t2)),
        ],
        theta,
    ))
}

/// ∂E/∂(p1, p2, p3, p4) of a crease spring of stiffness `k` and target `target`, and its θ;
/// `None` under the guards.
pub fn crease_gradient<T: Real>(
    p: [V3<T>; 4],
    k: f64,
    target: f64,
    reference: f64,
) -> Option<([V3<T>; 4], T)> {
    let (dtheta, theta) = crease_dtheta(p, reference)?;
    let s = T::of(k) * (theta - T::of(target));
    Some((dtheta.map(|d| d.scale(s)), theta))
}

/// A crease's energy at the θ unwrapped against `reference` (0 under the guards, as its
/// gradient is).
pub fn crease_energy(p: [[f64; 3]; 4], k: f64, target: f64, reference: f64) -> f64 {
    match crease_gradient(p.map(V3::<f64>::of), k, target, reference) {
        Some((_, t)) => 0.5 * k * (t - target) * (t - target),
        None => 0.0,
    }
}

/// The Hessian (3m × 3m, row-major) of an element of `m ≤ 4` nodes at `x`, from its
/// gradient `grad` run once on [`DualVec`]s seeded with the 3m coordinate directions: column j is
/// the derivative of the gradient along coordinate j. Symmetrised (the two halves agree to
/// rounding).
pub fn hessian<const M: usize>(
    x: [[f64; 3]; M],
    grad: impl Fn([V3<DualVec>; M]) -> Option<[V3<DualVec>; M]>,
) -> Option<Vec<f64>> {
    let n = 3 * M;
    assert!(
        n <= DUAL_LANES,
        "an element of {M} nodes has more coordinates than a DualVec carries"
    );
    let mut h = vec![0.0; n * n];
    let seeded: [V3<DualVec>; M] = std::array::from_fn(|a| {
        V3(std::array::from_fn(|c| {
            DualVec::variable(x[a][c], 3 * a + c)
        }))
    });
    let g = grad(seeded)?;
    for a in 0..M {
        for c in 0..3 {
            let row = 3 * a + c;
            h[row * n..row * n + n].copy_from_slice(&g[a].0[c].d[..n]);
        }
    }
    for i in 0..n {
        for j in 0..i {
            let s = 0.5 * (h[i * n + j] + h[j * n + i]);
            h[i * n + j] = s;
            h[j * n + i] = s;
        }
    }
    Some(h)
}

/// Eigenvalues and eigenvectors (columns of `v`, row-major) of the symmetric n × n matrix
/// `a`, by cyclic Jacobi rotations.
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    let norm: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..60 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum::<f64>()
            .sqrt();
        if off <= 1e-15 * norm || norm == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let (app, aqq) = (a[p * n + p], a[q * n + q]);
                let tau = (aqq - app) / (2.0 * apq);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

/// The nearest positive semidefinite matrix to the symmetric `h` (n × n): its negative
/// eigenvalues clamped to zero. Returns how many were clamped.
pub fn project_psd(h: &mut [f64], n: usize) -> usize {
    let (lambda, v) = symmetric_eigen(h, n);
    let negative = lambda.iter().filter(|&&l| l < 0.0).count();
    if negative == 0 {
        return 0;
    }
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] = (0..n)
                .map(|k| v[i * n + k] * lambda[k].max(0.0) * v[j * n + k])
                .sum();
        }
    }
    negative
}

/// A bar's Hessian (6×6, row-major, nodes p then q) projected to positive semidefinite in
/// closed form: `k [(1 − l0/l)⁺ (I − n nᵀ) + n nᵀ]` in the ±1 pattern of the two nodes (the
/// transverse part, negative in compression, clamped at zero).
pub fn bar_hessian_psd(p: [f64; 3], q: [f64; 3], rest: f64, k: f64) -> [f64; 36] {
    bar_hessian(p, q, rest, k, true)
}

/// A bar's exact Hessian in closed form, `k [(1 − l0/l) (I − n nᵀ) + n nᵀ]` in the ±1
/// pattern, with the transverse factor clamped at zero when `clamp` (see
/// [`bar_hessian_psd`]).
pub fn bar_hessian(p: [f64; 3], q: [f64; 3], rest: f64, k: f64, clamp: bool) -> [f64; 36] {
    let d = V3::<f64>::of(q) - V3::of(p);
    let l = d.length();
    let mut h = [0.0; 36];
    if l == 0.0 {
        return h;
    }
    let n = d.scale(1.0 / l).0;
    let t = if clamp {
        (1.0 - rest / l).max(0.0)
    } else {
        1.0 - rest / l
    };
    for i in 0..3 {
        for j in 0..3 {
            let eye = if i == j { 1.0 } else { 0.0 };
            let v = k * (t * (eye - n[i] * n[j]) + n[i] * n[j]);
            h[i * 6 + j] = v;
            h[(i + 3) * 6 + j + 3] = v;
            h[i * 6 + j + 3] = -v;
            h[(i + 3) * 6 + j] = -v;
        }
    }
    h
}

/// The matrix of `x ×`: `skew(x) y = x × y`.
fn skew(x: [f64; 3]) -> [[f64; 3]; 3] {
    [[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]]
}

/// ∇α of the corner at node `o` of a face (sides `u = p_j − p_o`, `v = p_l − p_o`, their
/// squared lengths `lu`, `lv`, the face's unit normal `n`) over the face's 9 coordinates:
/// `−n × u / |u|²` at `j`, `n × v / |v|²` at `l`, minus their sum at `o`.
fn corner_gradient(
    n: V3<f64>,
    u: V3<f64>,
    v: V3<f64>,
    lu: f64,
    lv: f64,
    (o, j, l): (usize, usize, usize),
) -> [f64; 9] {
    let gj = (-n.cross(u)).scale(1.0 / lu);
    let gl = n.cross(v).scale(1.0 / lv);
    let mut g = [0.0; 9];
    for c in 0..3 {
        g[3 * j + c] = gj.0[c];
        g[3 * l + c] = gl.0[c];
        g[3 * o + c] = -(gj.0[c] + gl.0[c]);
    }
    g
}

/// The exact Hessian of a face's three angle springs (9×9, row-major) in closed form:
/// `k Σ (∇α ∇αᵀ + (α − α0) ∇²α)` over the corners the guards keep (the first term is
/// [`face_gauss_newton`]), equal (to rounding) to [`hessian`] of [`face_gradient`] and
/// several times cheaper (criterion group `element_hessians`). A corner's angle is
/// `α = atan2(s, c)` with `s = |u × v|` (twice the triangle's area, the same for its three
/// corners) and `c = u · v` of its sides `u`, `v`; with `D = s² + c² = |u|² |v|²`,
/// `∇α = (c ∇s − s ∇c) / D` and `∇²α = (c ∇²s − s ∇²c) / D − (∇α bᵀ + b ∇αᵀ)`,
/// `b = (c ∇c + s ∇s) / D`. So `∇²s`, which is of the triangle, is found once: node `i`'s
/// `∂s/∂p_i = n × e_i` (`e_i = p_{i+2} − p_{i+1}`, `n` the unit normal), and since every
/// edge lies in the plane, the node block `(i, m)` of `∇²s` is `(e_i · e_m / s) n nᵀ`
/// plus `−[n]×` where `m = i + 1`, `[n]×` where `i = m + 1` (mod 3); `∇²c` has `±I`
/// blocks only (`2I` at the corner, `−I` between it and either side's end, `I` between
/// the two ends).
pub fn face_hessian(a: [f64; 3], b: [f64; 3], c: [f64; 3], rest: [f64; 3], k: f64) -> [f64; 81] {
    let mut h = [0.0; 81];
    let p = [a, b, c].map(V3::<f64>::of);
    let n = normal(p[0], p[1], p[2]);
    let s = (p[1] - p[0]).cross(p[2] - p[0]).length();
    if n.0 == [0.0; 3] || s == 0.0 {
        return h;
    }
    let g2 = FACE_GUARD * FACE_GUARD;
    let e: [V3<f64>; 3] = std::array::from_fn(|i| p[(i + 2) % 3] - p[(i + 1) % 3]);
    let mut ds = [0.0; 9];
    for (i, ei) in e.iter().enumerate() {
        ds[3 * i..3 * i + 3].copy_from_slice(&n.cross(*ei).0);
    }
    // Entries of the lower triangle only (row ≥ column), mirrored at the end.
    let lower = |a: usize, b: usize, x: usize| {
        let (r, q) = (3 * a + x, 3 * b + x);
        r.max(q) * 9 + r.min(q)
    };
    // Σ k (α − α0) c / D over the corners: the factor of ∇²s.
    let mut on_s = 0.0;
    for (i, (o, j, l)) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)].into_iter().enumerate() {
        let (u, v) = (p[j] - p[o], p[l] - p[o]);
        let (lu, lv) = (u.length_squared(), v.length_squared());
        if lu < g2 || lv < g2 {
            continue;
        }
        let cs = u.dot(v);
        let r2 = lu * lv;
        let d = k * (s.atan2(cs) - rest[i]);
        // ∇α as the gradient has it, ∇c, and b.
        let ga = corner_gradient(n, u, v, lu, lv, (o, j, l));
        let mut dc = [0.0; 9];
        for x in 0..3 {
            dc[3 * j + x] = v.0[x];
            dc[3 * l + x] = u.0[x];
            dc[3 * o + x] = -(u.0[x] + v.0[x]);
        }
        let bv: [f64; 9] = std::array::from_fn(|q| (cs * dc[q] + s * ds[q]) / r2);
        // k ∇α ∇αᵀ − k (α − α0) (∇α bᵀ + b ∇αᵀ).
        for r in 0..9 {
            for q in 0..=r {
                h[r * 9 + q] += k * ga[r] * ga[q] - d * (ga[r] * bv[q] + bv[r] * ga[q]);
            }
        }
        on_s += d * cs / r2;
        // − k (α − α0) s / D ∇²c.
        let gamma = d * s / r2;
        for x in 0..3 {
            h[lower(j, l, x)] -= gamma;
            h[lower(o, o, x)] -= 2.0 * gamma;
            h[lower(o, j, x)] += gamma;
            h[lower(o, l, x)] += gamma;
        }
    }
    // on_s ∇²s.
    let skew_n = skew(n.0);
    for i in 0..3 {
        for m in 0..=i {
            let g = on_s * e[i].dot(e[m]) / s;
            let t = if m == (i + 1) % 3 {
                -on_s
            } else if i == (m + 1) % 3 {
                on_s
            } else {
                0.0
            };
            for x in 0..3 {
                let ys = if i == m { x + 1 } else { 3 };
                for y in 0..ys {
                    h[(3 * i + x) * 9 + 3 * m + y] += g * (n.0[x] * n.0[y]) + t * skew_n[x][y];
                }
            }
        }
    }
    for r in 0..9 {
        for q in 0..r {
            h[q * 9 + r] = h[r * 9 + q];
        }
    }
    h
}

/// The exact Hessian of a crease spring (12×12, row-major, nodes p1, p2, p3, p4) in closed
/// form, `k (∇θ ∇θᵀ + (θ − θ*) ∇²θ)`, equal (to rounding) to [`hessian`] of
/// [`crease_gradient`] and about 5 times cheaper (criterion group `element_hessians`);
/// the first term is [`crease_gauss_newton_of`]; `None` under the guards. From
/// `∇θ = Σ_i c_i ⊗ q_i` (wings i = 1, 2; `q_i = n_i / h_i = L w_i / |w_i|²` with `w_i` the
/// wing's unnormalised normal and `L` the crease length; node weights `c_i` = 1 at the
/// wing, `−(1 − t_i)` at p3, `−t_i` at p4): `∇²θ = Σ_i (c_i ⊗ I) ∂q_i + (0, 0, 1, −1) ⊗ q_i
/// ∂t_iᵀ`, with `∂q = w / |w|² ∂L + L / |w|² (I − 2 ŵ ŵᵀ) ∂w`.
pub fn crease_hessian(p: [[f64; 3]; 4], k: f64, target: f64, reference: f64) -> Option<[f64; 144]> {
    let (dtheta, theta) = crease_dtheta(p.map(V3::<f64>::of), reference)?;
    Some(crease_hessian_of(
        p,
        k,
        target,
        &dtheta.map(|d| d.value()),
        theta,
    ))
}

/// [`crease_hessian`] with the crease's [`crease_dtheta`] (its gradient `dtheta` and angle
/// `theta`, found outside the guards) already taken, as the solver's assembly has it.
pub fn crease_hessian_of(
    p: [[f64; 3]; 4],
    k: f64,
    target: f64,
    dtheta: &[[f64; 3]; 4],
    theta: f64,
) -> [f64; 144] {
    let x = p.map(V3::<f64>::of);
    let [p1, p2, p3, p4] = x;
    let e = p4 - p3;
    let l2 = e.length_squared();
    let l = l2.sqrt();
    let eh = e.scale(1.0 / l);
    // A 3 × 12 derivative, as rows over the 12 coordinates.
    type D3 = [[f64; 12]; 3];
    // m · (E_a − E_b): a 3 × 3 matrix on node a, minus it on node b.
    fn on_nodes(m: [[f64; 3]; 3], a: usize, b: usize, out: &mut D3) {
        for r in 0..3 {
            for c in 0..3 {
                out[r][3 * a + c] += m[r][c];
                out[r][3 * b + c] -= m[r][c];
            }
        }
    }
    let neg = |m: [[f64; 3]; 3]| m.map(|r| r.map(|v| -v));
    let vec_on = |v: V3<f64>, a: usize, b: usize, out: &mut [f64; 12]| {
        for c in 0..3 {
            out[3 * a + c] += v.0[c];
            out[3 * b + c] -= v.0[c];
        }
    };
    let mut dl = [0.0; 12];
    vec_on(eh, 3, 2, &mut dl);
    let mut h = [0.0; 144];
    // Wing 1: w = e × a, a = p1 − p3; wing 2: w = f × b, f = p3 − p4, b = p2 − p4. Each
    // wing's terms are over its own node and the crease's two (the other wing's rows and
    // columns are zero): 9 of the 12 coordinates.
    for wing in 0..2 {
        let nodes = [wing, 2, 3];
        let cols: [usize; 9] = std::array::from_fn(|i| 3 * nodes[i / 3] + i % 3);
        let (w, dw) = if wing == 0 {
            let a = p1 - p3;
            let mut dw: D3 = [[0.0; 12]; 3];
            on_nodes(neg(skew(a.0)), 3, 2, &mut dw);
            on_nodes(skew(e.0), 0, 2, &mut dw);
            (e.cross(a), dw)
        } else {
            let (f, b) = (p3 - p4, p2 - p4);
            let mut dw: D3 = [[0.0; 12]; 3];
            on_nodes(neg(skew(b.0)), 2, 3, &mut dw);
            on_nodes(skew(f.0), 1, 3, &mut dw);
            (f.cross(b), dw)
        };
        let w2 = w.length_squared();
        let wh = w.scale(1.0 / w2.sqrt());
        let q = w.scale(l / w2);
        // ∂q = w / |w|² ∂L + L / |w|² (I − 2 ŵ ŵᵀ) ∂w.
        let mut dq: D3 = [[0.0; 12]; 3];
        for &c in &cols {
            let along = (0..3).map(|m| wh.0[m] * dw[m][c]).sum::<f64>();
            for r in 0..3 {
                dq[r][c] = w.0[r] / w2 * dl[c] + l / w2 * (dw[r][c] - 2.0 * wh.0[r] * along);
            }
        }
        // t = e · s / L² (s = p_wing − p3) and its derivative.
        let sv = if wing == 0 { p1 - p3 } else { p2 - p3 };
        let es = e.dot(sv);
        let t = es / l2;
        let mut dt = [0.0; 12];
        vec_on(
            sv.scale(1.0 / l2) - e.scale(2.0 * es / (l2 * l2)),
            3,
            2,
            &mut dt,
        );
        vec_on(e.scale(1.0 / l2), wing, 2, &mut dt);
        let mut cw = [0.0; 4];
        cw[wing] = 1.0;
        cw[2] = -(1.0 - t);
        cw[3] = -t;
        let d34 = [0.0, 0.0, 1.0, -1.0];
        for node in nodes {
            for r in 0..3 {
                let row = 3 * node + r;
                for &c in &cols {
                    h[row * 12 + c] += cw[node] * dq[r][c] + d34[node] * q.0[r] * dt[c];
                }
            }
        }
    }
    let s = k * (theta - target);
    let flat = dtheta.as_flattened();
    // k ∇θ ∇θᵀ + s ∇²θ (symmetrised: the two halves agree to rounding).
    let mut out = [0.0; 144];
    for r in 0..12 {
        for c in 0..=r {
            let v = k * flat[r] * flat[c] + s * 0.5 * (h[r * 12 + c] + h[c * 12 + r]);
            out[r * 12 + c] = v;
            out[c * 12 + r] = v;
        }
    }
    out
}

/// The Gauss–Newton part of a face's Hessian, `k Σ ∇α ∇αᵀ` over its three angles (9×9,
/// row-major): positive semidefinite by construction; the dropped part, `k (α − α0) ∇²α`,
/// vanishes at rest angles.
pub fn face_gauss_newton(a: [f64; 3], b: [f64; 3], c: [f64; 3], k: f64) -> [f64; 81] {
    let p = [a, b, c].map(V3::<f64>::of);
    let mut h = [0.0; 81];
    let n = normal(p[0], p[1], p[2]);
    if n.0 == [0.0; 3] {
        return h;
    }
    let g2 = FACE_GUARD * FACE_GUARD;
    for (o, j, l) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
        let (u, v) = (p[j] - p[o], p[l] - p[o]);
        let (lu, lv) = (u.length_squared(), v.length_squared());
        if lu < g2 || lv < g2 {
            continue;
        }
        let g = corner_gradient(n, u, v, lu, lv, (o, j, l));
        for r in 0..9 {
            for s in 0..9 {
                h[r * 9 + s] += k * g[r] * g[s];
            }
        }
    }
    h
}

/// The Gauss–Newton part of a crease's Hessian, `k ∇θ ∇θᵀ` (12×12, row-major), from ∇θ
/// ([`crease_dtheta`]): positive semidefinite; the dropped part, `k (θ − θ*) ∇²θ`, vanishes
/// at the target.
pub fn crease_gauss_newton_of(dtheta: &[[f64; 3]; 4], k: f64) -> [f64; 144] {
    let flat = dtheta.as_flattened();
    let mut h = [0.0; 144];
    for r in 0..12 {
        for s in 0..12 {
            h[r * 12 + s] = k * flat[r] * flat[s];
        }
    }
    h
}

/// [`crease_gauss_newton_of`] at positions `p`; `None` under the guards.
pub fn crease_gauss_newton(p: [[f64; 3]; 4], k: f64, reference: f64) -> Option<[f64; 144]> {
    let (d, _) = crease_dtheta(p.map(V3::<f64>::of), reference)?;
    Some(crease_gauss_newton_of(&d.map(|v| v.value()), k))
}
