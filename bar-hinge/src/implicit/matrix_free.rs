//! The Newton system kept element by element, with no global matrix: each element's
//! Hessian as its upper 3×3 node blocks, multiplied by gathering over the model's own
//! per-node incidence lists ([`Model::node_bars`], [`Model::node_faces`],
//! [`Model::node_creases`]), so that every node computes its own rows and writes only them.
//! This is the layout the GPU conjugate gradients (`gpu_solver::GpuCg`) upload as it is,
//! and [`ElementSystem::solve_cg`] is their CPU twin: the same preconditioner, the same
//! iteration, the same stopping rule.
//!
//! ## Layout (plain `f64` arrays, 3×3 blocks row-major)
//!
//! * [`ElementSystem::bar_blocks`]: 9 per bar, the block `K` of the bar's Hessian
//!   `[[K, −K], [−K, K]]` (a bar's energy depends on `x₁ − x₀` only, so this is exact).
//! * [`ElementSystem::face_blocks`]: 54 per triangle, its 6 blocks `(a, b)`, `a ≤ b`.
//! * [`ElementSystem::crease_blocks`]: 90 per crease, its 10 blocks `(a, b)`, `a ≤ b`.
//!
//! Block `(a, b)` of an element of `m` nodes is number `a m − a (a − 1) / 2 + (b − a)`
//! ([`block_index`]); block `(b, a)` is its transpose. Vectors are `3 × nodes` long and zero
//! at fixed nodes. Memory: about 3.2 KB per node of a triangulated sheet (3 bars, 2 faces,
//! 3 creases per node).

use super::system::CgReport;
use crate::model::{Csr, Model};
use rayon::prelude::*;

/// `f64`s per bar, face and crease in the block arrays.
pub const BAR_BLOCK: usize = 9;
/// See [`BAR_BLOCK`].
pub const FACE_BLOCK: usize = 54;
/// See [`BAR_BLOCK`].
pub const CREASE_BLOCK: usize = 90;

/// Nodes below which a product runs on one thread.
const PARALLEL_NODES: usize = 4096;

/// The number of block `(a, b)`, `a ≤ b`, of an element of `m` nodes.
#[inline]
pub const fn block_index(m: usize, a: usize, b: usize) -> usize {
    a * m - a * a.saturating_sub(1) / 2 + (b - a)
}

/// The element-by-element Newton matrix and the topology it is gathered over (copied from
/// the model once, so that a GPU backend needs nothing else).
#[derive(Clone, Debug, PartialEq)]
pub struct ElementSystem {
    /// Bar end nodes.
    pub bars: Vec<[u32; 2]>,
    /// Triangle nodes.
    pub faces: Vec<[u32; 3]>,
    /// Crease nodes `[p1, p2, p3, p4]`.
    pub creases: Vec<[u32; 4]>,
    /// Per node: `bar << 1 | side`.
    pub node_bars: Csr,
    /// Per node: `face << 2 | corner`.
    pub node_faces: Csr,
    /// Per node: `crease << 2 | role`.
    pub node_creases: Csr,
    /// Per node: 1 free, 0 fixed (eliminated: its rows and columns are left out).
    pub free: Vec<u32>,
    /// See the module doc.
    pub bar_blocks: Vec<f64>,
    /// See the module doc.
    pub face_blocks: Vec<f64>,
    /// See the module doc.
    pub crease_blocks: Vec<f64>,
    /// Added to every free diagonal entry (the backward-Euler inertia `1 / h²`).
    pub shift: f64,
}

/// How a conjugate-gradient solve is asked to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgSettings {
    /// Added to the diagonal (the regularisation `μ`), besides [`ElementSystem::shift`].
    pub mu: f64,
    /// Stop at `‖b − A x‖ ≤ tolerance ‖b‖`.
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iterations: u64,
}

impl ElementSystem {
    /// A zero matrix over `model`'s elements with the nodes `fixed` eliminated.
    pub fn new(model: &Model, fixed: &[bool]) -> ElementSystem {
        ElementSystem {
            bars: model.bars.clone(),
            faces: model.faces.clone(),
            creases: model.creases.clone(),
            node_bars: model.node_bars.clone(),
            node_faces: model.node_faces.clone(),
            node_creases: model.node_creases.clone(),
            free: fixed.iter().map(|&f| (!f) as u32).collect(),
            bar_blocks: vec![0.0; BAR_BLOCK * model.bars.len()],
            face_blocks: vec![0.0; FACE_BLOCK * model.faces.len()],
            crease_blocks: vec![0.0; CREASE_BLOCK * model.creases.len()],
            shift: 0.0,
        }
    }

    /// [`ElementSystem::new`] with the contact pairs `contacts` (4 nodes each) appended to
    /// the creases: the same blocks, gathered the same way, so that every backend handles
    /// them with no change.
    pub fn with_contacts(model: &Model, fixed: &[bool], contacts: &[[u32; 4]]) -> ElementSystem {
        let mut s = ElementSystem::new(model, fixed);
        if contacts.is_empty() {
            return s;
        }
        s.creases.extend_from_slice(contacts);
        let mut items: Vec<(u32, u32)> = Vec::with_capacity(4 * s.creases.len());
        for i in 0..model.nodes() {
            for &item in model.node_creases.of(i) {
                items.push((i as u32, item));
            }
        }
        let first = model.creases.len() as u32;
        for (k, q) in contacts.iter().enumerate() {
            for (role, &n) in q.iter().enumerate() {
                items.push((n, (first + k as u32) << 2 | role as u32));
            }
        }
        s.node_creases = Csr::build(model.nodes(), &items);
        s.crease_blocks = vec![0.0; CREASE_BLOCK * s.creases.len()];
        s
    }

    /// Nodes.
    pub fn nodes(&self) -> usize {
        self.free.len()
    }

    /// Sets every block and the shift to zero.
    pub fn clear(&mut self) {
        for v in [
            &mut self.bar_blocks,
            &mut self.face_blocks,
            &mut self.crease_blocks,
        ] {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        self.shift = 0.0;
    }

    /// Adds element `e`'s dense Hessian `h` (3m × 3m, row-major); elements are numbered
    /// bars, then faces, then creases.
    pub fn add_element(&mut self, e: usize, h: &[f64]) {
        let (nb, nf) = (self.bars.len(), self.faces.len());
        let (blocks, m, e) = if e < nb {
            // Only K = the (0, 0) block.
            let k = &mut self.bar_blocks[BAR_BLOCK * e..BAR_BLOCK * (e + 1)];
            for r in 0..3 {
                for c in 0..3 {
                    k[3 * r + c] += h[r * 6 + c];
                }
            }
            return;
        } else if e < nb + nf {
            (&mut self.face_blocks, 3, e - nb)
        } else {
            (&mut self.crease_blocks, 4, e - nb - nf)
        };
        let size = 9 * m * (m + 1) / 2;
        let out = &mut blocks[size * e..size * (e + 1)];
        for a in 0..m {
            for b in a..m {
                let k = 9 * block_index(m, a, b);
                for r in 0..3 {
                    for c in 0..3 {
                        out[k + 3 * r + c] += h[(3 * a + r) * 3 * m + 3 * b + c];
                    }
                }
            }
        }
    }

    /// Node `i`'s rows of `(A + mu I) x`.
    fn row(&self, i: usize, x: &[f64], mu: f64) -> [f64; 3] {
        let mut y = [0.0; 3];
        if self.free[i] == 0 {
            return y;
        }
        let at = |j: u32| -> [f64; 3] {
            let j = 3 * j as usize;
            [x[j], x[j + 1], x[j + 2]]
        };
        let mut add = |blk: &[f64], v: [f64; 3], transposed: bool| {
            for r in 0..3 {
                for c in 0..3 {
                    let m = if transposed {
                        blk[3 * c + r]
                    } else {
                        blk[3 * r + c]
                    };
                    y[r] += m * v[c];
                }
            }
        };
        let xi = at(i as u32);
        for &item in self.node_bars.of(i) {
            let (bar, side) = ((item >> 1) as usize, (item & 1) as usize);
            let xo = at(self.bars[bar][1 - side]);
            let d = [xi[0] - xo[0], xi[1] - xo[1], xi[2] - xo[2]];
            add(&self.bar_blocks[BAR_BLOCK * bar..], d, false);
        }
        for &item in self.node_faces.of(i) {
            let (f, a) = ((item >> 2) as usize, (item & 3) as usize);
            let blk = &self.face_blocks[FACE_BLOCK * f..FACE_BLOCK * (f + 1)];
            for (b, &j) in self.faces[f].iter().enumerate() {
                let k = 9 * block_index(3, a.min(b), a.max(b));
                add(&blk[k..k + 9], at(j), a > b);
            }
        }
        for &item in self.node_creases.of(i) {
            let (c, a) = ((item >> 2) as usize, (item & 3) as usize);
            let blk = &self.crease_blocks[CREASE_BLOCK * c..CREASE_BLOCK * (c + 1)];
            for (b, &j) in self.creases[c].iter().enumerate() {
                let k = 9 * block_index(4, a.min(b), a.max(b));
                add(&blk[k..k + 9], at(j), a > b);
            }
        }
        let s = self.shift + mu;
        [y[0] + s * xi[0], y[1] + s * xi[1], y[2] + s * xi[2]]
    }

    /// `y = (A + mu I) x` over all `3 × nodes` entries (zero at fixed nodes); `x` must be
    /// zero at fixed nodes.
    pub fn multiply(&self, x: &[f64], y: &mut [f64], mu: f64) {
        let run = |(i, out): (usize, &mut [f64])| out.copy_from_slice(&self.row(i, x, mu));
        if self.nodes() >= PARALLEL_NODES {
            y.par_chunks_mut(3).enumerate().for_each(run);
        } else {
            y.chunks_mut(3).enumerate().for_each(run);
        }
    }

    /// Node `i`'s diagonal block of `A` (row-major), the shift included.
    pub fn diagonal_block(&self, i: usize) -> [f64; 9] {
        let mut d = [0.0; 9];
        let mut add = |blk: &[f64]| {
            for k in 0..9 {
                d[k] += blk[k];
            }
        };
        for &item in self.node_bars.of(i) {
            add(&self.bar_blocks[BAR_BLOCK * (item >> 1) as usize..]);
        }
        for &item in self.node_faces.of(i) {
            let (f, a) = ((item >> 2) as usize, (item & 3) as usize);
            add(&self.face_blocks[FACE_BLOCK * f + 9 * block_index(3, a, a)..]);
        }
        for &item in self.node_creases.of(i) {
            let (c, a) = ((item >> 2) as usize, (item & 3) as usize);
            add(&self.crease_blocks[CREASE_BLOCK * c + 9 * block_index(4, a, a)..]);
        }
        for k in [0, 4, 8] {
            d[k] += self.shift;
        }
        d
    }

    /// The block-Jacobi preconditioner: each free node's diagonal block plus `mu I`,
    /// inverted (the identity where a block is singular; zero at fixed nodes).
    pub fn preconditioner(&self, mu: f64) -> Vec<[f64; 9]> {
        let one = |i: usize| {
            if self.free[i] == 0 {
                return [0.0; 9];
            }
            let mut d = self.diagonal_block(i);
            for k in [0, 4, 8] {
                d[k] += mu;
            }
            super::system::invert3(&d).unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
        };
        (0..self.nodes()).map(one).collect()
    }

    /// Solves `(A + mu I) x = b` (b, `3 × nodes` long and zero at fixed nodes, overwritten by
    /// x) by conjugate gradients with the block-Jacobi preconditioner, from x = 0; stops at
    /// `‖r‖ ≤ tolerance ‖b‖`, at the cap, or when `pᵀ A p ≤ 0` (not positive definite).
    pub fn solve_cg(&self, b: &mut [f64], s: &CgSettings) -> CgReport {
        let n = b.len();
        let pre = self.preconditioner(s.mu);
        let apply = |r: &[f64], z: &mut [f64]| {
            for (i, m) in pre.iter().enumerate() {
                let v = &r[3 * i..3 * i + 3];
                for k in 0..3 {
                    z[3 * i + k] = m[3 * k] * v[0] + m[3 * k + 1] * v[1] + m[3 * k + 2] * v[2];
                }
            }
        };
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let bb = dot(b, b);
        let mut x = vec![0.0; n];
        if bb == 0.0 {
            return CgReport {
                iterations: 0,
                relative_residual: 0.0,
                converged: true,
            };
        }
        let threshold = s.tolerance * s.tolerance * bb;
        let mut r = b.to_vec();
        let mut z = vec![0.0; n];
        apply(&r, &mut z);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut rr = bb;
        let mut ap = vec![0.0; n];
        let mut it = 0;
        while it < s.max_iterations {
            self.multiply(&p, &mut ap, s.mu);
            let pap = dot(&p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = rz / pap;
            for k in 0..n {
                x[k] += alpha * p[k];
                r[k] -= alpha * ap[k];
            }
            apply(&r, &mut z);
            let rz_new = dot(&r, &z);
            rr = dot(&r, &r);
            it += 1;
            if rr <= threshold {
                break;
            }
            let beta = rz_new / rz;
            rz = rz_new;
            for k in 0..n {
                p[k] = z[k] + beta * p[k];
            }
        }
        b.copy_from_slice(&x);
        let rel = (rr / bb).sqrt();
        CgReport {
            iterations: it,
            relative_residual: rel,
            converged: rr <= threshold,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_numbers_run_over_the_upper_triangle_in_order() {
        for m in [2usize, 3, 4] {
            let mut next = 0;
            for a in 0..m {
                for b in a..m {
                    assert_eq!(block_index(m, a, b), next, "m {m} ({a}, {b})");
                    next += 1;
                }
            }
            assert_eq!(next, m * (m + 1) / 2);
        }
    }
}
