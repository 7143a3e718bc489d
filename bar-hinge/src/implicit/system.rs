//! The linear system of one Newton iteration: the free degrees of freedom (3 per node, fixed
//! nodes eliminated), the lower triangle of the stiffness matrix in compressed columns (its
//! pattern built once per model from the elements' node sets), and its sparse Cholesky
//! factorisation with faer, the symbolic part computed once and reused by every iteration;
//! or, for conjugate gradients, no global matrix at all: the element blocks of
//! [`super::matrix_free::ElementSystem`].

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side};

use super::matrix_free::ElementSystem;
use crate::model::Model;

/// Systems of at most this many free degrees of freedom find their elements' entries in a
/// dense `n × n` table (at most 256 KiB) when they are set up.
const DENSE_TABLE_MAX: usize = 256;

/// The sparsity pattern over the free degrees of freedom and the values being assembled.
pub struct System {
    /// Free index of each degree of freedom `3 node + axis`, `u32::MAX` when fixed.
    pub free_of: Vec<u32>,
    /// How many are free.
    pub n: usize,
    /// Column starts (lower triangle, rows sorted within a column).
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// The values, in `row_idx` order.
    pub values: Vec<f64>,
    symbolic: Option<SymbolicCholesky<usize>>,
    /// The numeric factor's values (`symbolic.len_val()` of them), valid when `factored`.
    l_values: Vec<f64>,
    /// Whether the last factorisation (sparse or dense) succeeded.
    factored: bool,
    /// Scratch memory for the numeric factorisation and the solves, sized once.
    scratch: Option<MemBuffer>,
    /// The dense Cholesky factor (lower triangle, column-major `n × n`) of a small system
    /// (at most [`DENSE_MAX`] free degrees of freedom), in place of the sparse one.
    dense: Option<Vec<f64>>,
    /// Per element (in the order of [`System::new`]'s list), each entry of the lower
    /// triangle of its `3m × 3m` Hessian over free degrees of freedom, row by row (`p ≥
    /// q`): where it goes in `values` and where it is in the row-major Hessian (`3m p + q`).
    /// Entries of fixed degrees of freedom are left out.
    slots: Vec<(u32, u32)>,
    /// Where each element's slots start.
    slot_start: Vec<usize>,
    /// The element-by-element matrix, in place of the compressed columns (which are then
    /// left empty), for matrix-free conjugate gradients.
    pub elements: Option<ElementSystem>,
}

/// The free index of each degree of freedom `3 node + axis` (`u32::MAX` for the nodes
/// `fixed`), and how many are free.
fn free_indices(fixed: &[bool]) -> (Vec<u32>, usize) {
    let mut free_of = vec![u32::MAX; 3 * fixed.len()];
    let mut n = 0;
    for (i, &f) in fixed.iter().enumerate() {
        if !f {
            for c in 0..3 {
                free_of[3 * i + c] = n as u32;
                n += 1;
            }
        }
    }
    (free_of, n)
}

/// Systems with at most this many free degrees of freedom are factorised dense, larger
/// ones by faer's supernodal sparse Cholesky (dense blocks of columns with the same
/// pattern). A dense Cholesky (`n³/3` operations, no permutation or symbolic bookkeeping)
/// beats the sparse one's fixed costs on small systems: with its right-looking column
/// updates, per solve on the shared patterns at 50 % (repeated solves, the faer
/// factorisation before), `birdBase.svg` (39 unknowns) 0.28 → 0.23 ms, `airplane.svg` (60)
/// 0.66 → 0.60, `flappingBird.svg` (72) 0.92 → 0.69, `frogBase.svg` (87) 1.34 → 1.26; and
/// slower at 180 (`traditionalCrane.svg`, 6.8 → 8.2 ms) and 291 (`hypar.svg`, 4.6 → 8.9).
/// (faer's simplicial factorisation, column by column, which it chooses itself up to a few
/// hundred nodes, was 10–33 % slower than the supernodal one from 60 nodes on and is not
/// used.)
pub const DENSE_MAX: usize = 120;

/// Factorises the symmetric matrix `a` (column-major `n × n`, the lower triangle read) in
/// place into its Cholesky factor `L` (lower triangle, column-major); `false` where a
/// pivot is not positive and finite (the matrix is not positive definite). Right-looking:
/// each column, once final, is scaled and subtracted from the columns after it, every
/// inner loop a contiguous `y −= s x` over a column's remaining rows, which the compiler
/// vectorises (the row-by-row dot products this replaced were no faster than faer's sparse
/// factorisation from 39 unknowns on; this one is, up to [`DENSE_MAX`]).
fn dense_cholesky(a: &mut [f64], n: usize) -> bool {
    for k in 0..n {
        let (done, rest) = a.split_at_mut((k + 1) * n);
        let col_k = &mut done[k * n..];
        let d = col_k[k];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let pivot = d.sqrt();
        col_k[k] = pivot;
        let inv = 1.0 / pivot;
        for v in &mut col_k[k + 1..] {
            *v *= inv;
        }
        let col_k = &col_k[..];
        for j in k + 1..n {
            let s = col_k[j];
            if s == 0.0 {
                continue;
            }
            let col_j = &mut rest[(j - k - 1) * n..(j - k) * n];
            for (y, x) in col_j[j..].iter_mut().zip(&col_k[j..]) {
                *y -= s * x;
            }
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place with the factor of [`dense_cholesky`] (column-major).
fn dense_solve(l: &[f64], n: usize, b: &mut [f64]) {
    // L y = b, column by column.
    for k in 0..n {
        let col = &l[k * n..(k + 1) * n];
        let y = b[k] / col[k];
        b[k] = y;
        for (v, x) in b[k + 1..].iter_mut().zip(&col[k + 1..]) {
            *v -= y * x;
        }
    }
    // Lᵀ x = y: row k of Lᵀ is column k of L.
    for k in (0..n).rev() {
        let col = &l[k * n..(k + 1) * n];
        let s: f64 = col[k + 1..]
            .iter()
            .zip(&b[k + 1..])
            .map(|(x, v)| x * v)
            .sum();
        b[k] = (b[k] - s) / col[k];
    }
}

/// Why a linear solve failed.
#[derive(Debug)]
pub struct NotPositiveDefinite;

impl System {
    /// The pattern of the elements `elements` (each a list of nodes) over `nodes` nodes,
    /// with the nodes `fixed` eliminated.
    pub fn new<'a>(
        nodes: usize,
        fixed: &[bool],
        elements: impl Iterator<Item = &'a [u32]>,
    ) -> System {
        let elements: Vec<&[u32]> = elements.collect();
        let (free_of, n) = free_indices(&fixed[..nodes]);
        // Node neighbours (itself included), from every element's node set.
        let mut nbrs: Vec<Vec<u32>> = (0..nodes as u32).map(|i| vec![i]).collect();
        for e in &elements {
            for &a in e.iter() {
                for &b in e.iter() {
                    if b > a {
                        nbrs[a as usize].push(b);
                    }
                }
            }
        }
        let mut col_ptr = vec![0usize];
        let mut row_idx = Vec::new();
        for (a, list) in nbrs.iter_mut().enumerate() {
            list.sort_unstable();
            list.dedup();
            for ca in 0..3 {
                let col = free_of[3 * a + ca];
                if col == u32::MAX {
                    continue;
                }
                // Rows r ≥ col: the later axes of node a, then every axis of the later
                // neighbours (free indices grow with node index).
                for &b in list.iter() {
                    for cb in 0..3 {
                        let r = free_of[3 * b as usize + cb];
                        if r != u32::MAX && r >= col {
                            row_idx.push(r as usize);
                        }
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        let values = vec![0.0; row_idx.len()];
        let mut sys = System {
            free_of,
            n,
            col_ptr,
            row_idx,
            values,
            symbolic: None,
            l_values: Vec::new(),
            factored: false,
            scratch: None,
            dense: None,
            slots: Vec::new(),
            slot_start: Vec::with_capacity(elements.len() + 1),
            elements: None,
        };
        let entries: usize = elements
            .iter()
            .map(|e| 3 * e.len() * (3 * e.len() + 1) / 2)
            .sum();
        sys.slots.reserve_exact(entries);
        // Small systems look their entries up in a dense table instead of searching each
        // column (the searches were 7 % of a 13-node solve).
        let table = (sys.n <= DENSE_TABLE_MAX).then(|| {
            let mut t = vec![u32::MAX; sys.n * sys.n];
            for col in 0..sys.n {
                for k in sys.col_ptr[col]..sys.col_ptr[col + 1] {
                    t[sys.row_idx[k] * sys.n + col] = k as u32;
                }
            }
            t
        });
        for e in &elements {
            sys.slot_start.push(sys.slots.len());
            let slots = sys.element_slots(e, table.as_deref());
            sys.slots.extend(slots);
        }
        sys.slot_start.push(sys.slots.len());
        sys
    }

    /// The matrix-free system of `model`'s elements with the nodes `fixed` eliminated: no
    /// compressed columns, no factorisation; [`ElementSystem::solve_cg`] gathers over the
    /// element blocks.
    /// The contact pairs `contacts` are 4-node elements after the creases.
    pub fn matrix_free(model: &Model, fixed: &[bool], contacts: &[[u32; 4]]) -> System {
        let (free_of, n) = free_indices(&fixed[..model.nodes()]);
        System {
            free_of,
            n,
            col_ptr: Vec::new(),
            row_idx: Vec::new(),
            values: Vec::new(),
            symbolic: None,
            l_values: Vec::new(),
            factored: false,
            scratch: None,
            dense: None,
            slots: Vec::new(),
            slot_start: Vec::new(),
            elements: Some(ElementSystem::with_contacts(model, fixed, contacts)),
        }
    }

    /// A free-length vector spread over every degree of freedom (zero at fixed ones).
    pub fn expand(&self, v: &[f64]) -> Vec<f64> {
        self.free_of
            .iter()
            .map(|&k| if k == u32::MAX { 0.0 } else { v[k as usize] })
            .collect()
    }

    /// The free part of a vector over every degree of freedom, into `out`.
    pub fn compress(&self, full: &[f64], out: &mut [f64]) {
        for (d, &k) in self.free_of.iter().enumerate() {
            if k != u32::MAX {
                out[k as usize] = full[d];
            }
        }
    }

    /// Stored entries (the lower triangle).
    pub fn nonzeros(&self) -> usize {
        self.row_idx.len()
    }

    /// Sets every value to zero.
    pub fn clear(&mut self) {
        if let Some(e) = &mut self.elements {
            e.clear();
        }
        self.values.iter_mut().for_each(|v| *v = 0.0);
    }

    /// The free entries of the lower triangle of an element over `nodes` (see `slots`): each
    /// one's place in `values`, found by a binary search in its column or read from `table`
    /// (every stored entry's place at `row · n + col`, for small systems), and in the
    /// element's row-major Hessian.
    fn element_slots(&self, nodes: &[u32], table: Option<&[u32]>) -> Vec<(u32, u32)> {
        let dofs: Vec<u32> = nodes
            .iter()
            .flat_map(|&a| (0..3).map(move |c| 3 * a as usize + c))
            .map(|d| self.free_of[d])
            .collect();
        let m = dofs.len();
        let mut out = Vec::with_capacity(m * (m + 1) / 2);
        for (p, &gp) in dofs.iter().enumerate() {
            for (q, &gq) in dofs[..=p].iter().enumerate() {
                if gp == u32::MAX || gq == u32::MAX {
                    continue;
                }
                // Stored in column min, row max (the lower triangle; symmetric).
                let (row, col) = (gp.max(gq) as usize, gp.min(gq) as usize);
                let at = match table {
                    Some(t) => t[row * self.n + col],
                    None => {
                        let (lo, hi) = (self.col_ptr[col], self.col_ptr[col + 1]);
                        match self.row_idx[lo..hi].binary_search(&row) {
                            Ok(k) => (lo + k) as u32,
                            Err(_) => u32::MAX,
                        }
                    }
                };
                if at != u32::MAX {
                    out.push((at, (p * m + q) as u32));
                }
            }
        }
        out
    }

    /// Adds element `e`'s dense Hessian `h` (3m × 3m, row-major, symmetric) over its nodes
    /// `nodes` (as listed to [`System::new`]), through its precomputed slots: one add per
    /// lower-triangle entry, no search.
    pub fn add_element(&mut self, e: usize, nodes: &[u32], h: &[f64]) {
        if let Some(es) = &mut self.elements {
            es.add_element(e, h);
            return;
        }
        debug_assert_eq!(h.len(), 9 * nodes.len() * nodes.len());
        let values = &mut self.values[..];
        for &(at, hi) in &self.slots[self.slot_start[e]..self.slot_start[e + 1]] {
            values[at as usize] += h[hi as usize];
        }
    }

    /// Adds `mu` to every diagonal entry.
    pub fn add_diagonal(&mut self, mu: f64) {
        if let Some(e) = &mut self.elements {
            e.shift += mu;
            return;
        }
        for col in 0..self.n {
            // The first row of each column is its diagonal.
            self.values[self.col_ptr[col]] += mu;
        }
    }

    /// The diagonal entries.
    pub fn diagonal(&self) -> Vec<f64> {
        if let Some(e) = &self.elements {
            let mut full = vec![0.0; self.free_of.len()];
            for i in 0..e.nodes() {
                let d = e.diagonal_block(i);
                for c in 0..3 {
                    full[3 * i + c] = d[4 * c];
                }
            }
            let mut out = vec![0.0; self.n];
            self.compress(&full, &mut out);
            return out;
        }
        (0..self.n).map(|c| self.values[self.col_ptr[c]]).collect()
    }

    /// y = A x for the symmetric matrix stored as its lower triangle.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        if let Some(e) = &self.elements {
            let mut full = vec![0.0; self.free_of.len()];
            e.multiply(&self.expand(x), &mut full, 0.0);
            self.compress(&full, y);
            return;
        }
        y.iter_mut().for_each(|v| *v = 0.0);
        for col in 0..self.n {
            for k in self.col_ptr[col]..self.col_ptr[col + 1] {
                let (r, v) = (self.row_idx[k], self.values[k]);
                y[r] += v * x[col];
                if r != col {
                    y[col] += v * x[r];
                }
            }
        }
    }

    /// Factorises the matrix: dense up to [`DENSE_MAX`] unknowns, else faer's supernodal
    /// sparse Cholesky after an approximate minimum-degree ordering; the symbolic analysis
    /// and the factor's memory are made on the first call and kept.
    pub fn factor(&mut self) -> Result<(), NotPositiveDefinite> {
        self.factored = false;
        if self.elements.is_some() {
            // Matrix-free: there is nothing to factorise.
            return Err(NotPositiveDefinite);
        }
        if self.n == 0 {
            return Ok(());
        }
        if self.n <= DENSE_MAX {
            let n = self.n;
            let mut a = self.dense.take().unwrap_or_default();
            a.clear();
            a.resize(n * n, 0.0);
            for col in 0..n {
                for k in self.col_ptr[col]..self.col_ptr[col + 1] {
                    // Row ≥ column: the lower triangle, column-major.
                    a[col * n + self.row_idx[k]] = self.values[k];
                }
            }
            let ok = dense_cholesky(&mut a, n);
            self.dense = Some(a);
            self.factored = ok;
            return if ok { Ok(()) } else { Err(NotPositiveDefinite) };
        }
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        if self.symbolic.is_none() {
            let params = CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            };
            let symbolic =
                factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, params)
                    .map_err(|_| NotPositiveDefinite)?;
            let req = symbolic
                .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
                .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
            self.scratch = Some(MemBuffer::try_new(req).map_err(|_| NotPositiveDefinite)?);
            self.l_values = vec![0.0; symbolic.len_val()];
            self.symbolic = Some(symbolic);
        }
        let (Some(symbolic), Some(scratch)) = (&self.symbolic, &mut self.scratch) else {
            return Err(NotPositiveDefinite);
        };
        let mat = SparseColMatRef::new(sym, &self.values);
        symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                mat,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(scratch),
                Default::default(),
            )
            .map_err(|_| NotPositiveDefinite)?;
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b with the last factorisation (b overwritten by x).
    pub fn solve_factored(&mut self, b: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        if self.n == 0 {
            return Ok(());
        }
        if self.n <= DENSE_MAX {
            let l = self
                .dense
                .as_ref()
                .filter(|_| self.factored)
                .ok_or(NotPositiveDefinite)?;
            dense_solve(l, self.n, b);
            return if b.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(NotPositiveDefinite)
            };
        }
        let (Some(symbolic), Some(scratch), true) =
            (&self.symbolic, &mut self.scratch, self.factored)
        else {
            return Err(NotPositiveDefinite);
        };
        let rhs = faer::MatMut::from_column_major_slice_mut(b, self.n, 1);
        LltRef::new(symbolic, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(scratch),
        );
        if b.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(NotPositiveDefinite)
        }
    }

    /// Factorises, then solves A x = b (b overwritten by x).
    pub fn solve(&mut self, b: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        self.factor()?;
        self.solve_factored(b)
    }
}

/// What a conjugate-gradient solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgReport {
    /// Iterations taken.
    pub iterations: u64,
    /// ‖b − A x‖ / ‖b‖ at the end.
    pub relative_residual: f64,
    /// Whether it reached the tolerance.
    pub converged: bool,
}

/// The inverse of a symmetric 3×3 matrix (row-major), or `None` when it is singular.
pub(crate) fn invert3(m: &[f64; 9]) -> Option<[f64; 9]> {
    let c = [
        m[4] * m[8] - m[5] * m[7],
        m[2] * m[7] - m[1] * m[8],
        m[1] * m[5] - m[2] * m[4],
        m[5] * m[6] - m[3] * m[8],
        m[0] * m[8] - m[2] * m[6],
        m[2] * m[3] - m[0] * m[5],
        m[3] * m[7] - m[4] * m[6],
        m[1] * m[6] - m[0] * m[7],
        m[0] * m[4] - m[1] * m[3],
    ];
    let det = m[0] * c[0] + m[1] * c[3] + m[2] * c[6];
    let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if det.abs() <= 1e-300 || det.abs() <= 1e-14 * scale * scale * scale {
        return None;
    }
    Some(c.map(|x| x / det))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of "elements" (node triples) with random positive semidefinite blocks, the
    /// first node fixed.
    fn random_system(nodes: usize, seed: u64) -> System {
        let mut rng = crate::test_rng::Rng(seed);
        let elements: Vec<[u32; 3]> = (0..nodes as u32 - 2).map(|i| [i, i + 1, i + 2]).collect();
        let mut fixed = vec![false; nodes];
        fixed[0] = true;
        let mut s = System::new(nodes, &fixed, elements.iter().map(|e| &e[..]));
        for (k, e) in elements.iter().enumerate() {
            // B Bᵀ with B 9×4: positive semidefinite of rank 4.
            let b: Vec<f64> = (0..36).map(|_| rng.unit() - 0.5).collect();
            let mut h = vec![0.0; 81];
            for i in 0..9 {
                for j in 0..9 {
                    h[i * 9 + j] = (0..4).map(|k| b[i * 4 + k] * b[j * 4 + k]).sum();
                }
            }
            s.add_element(k, e, &h);
        }
        s
    }

    #[test]
    fn assembly_multiplication_and_the_direct_solve_agree() {
        // 45 nodes (132 unknowns): the supernodal factorisation; 30 (87) and 9 (24): the
        // dense one.
        for nodes in [45, 30, 9] {
            let n = 3 * (nodes - 1);
            assert_eq!(n > DENSE_MAX, nodes == 45);
            solves_back(nodes);
        }
    }

    #[test]
    fn every_factorisation_refuses_what_is_not_positive_definite() {
        // 9 and 30 nodes: dense; 45: supernodal.
        for nodes in [9, 30, 45] {
            let mut s = random_system(nodes, 3);
            // Shifted by more than its largest diagonal entry: every diagonal entry negative,
            // certainly not positive definite.
            let big = s.diagonal().iter().fold(0.0f64, |m, v| m.max(v.abs()));
            s.add_diagonal(-2.0 * big);
            let mut b = vec![1.0; s.n];
            assert!(s.solve(&mut b).is_err(), "{nodes} nodes");
            // A failed factorisation leaves nothing to solve with.
            assert!(s.solve_factored(&mut b).is_err(), "{nodes} nodes");
            // Back, plus 1e-3: a positive semidefinite sum of blocks plus 1e-3 I is definite.
            s.add_diagonal(2.0 * big + 1e-3);
            let mut b = vec![1.0; s.n];
            assert!(s.solve(&mut b).is_ok(), "{nodes} nodes");
        }
    }

    fn solves_back(nodes: usize) {
        let mut s = random_system(nodes, 7);
        let mut rng = crate::test_rng::Rng(11);
        let x: Vec<f64> = (0..s.n).map(|_| rng.unit() - 0.5).collect();
        let mu = 1e-3;
        // b = (A + μ I) x, then the factorisation must give x back.
        let mut b = vec![0.0; s.n];
        s.multiply(&x, &mut b);
        for i in 0..s.n {
            b[i] += mu * x[i];
        }
        let mut direct = b.clone();
        s.add_diagonal(mu);
        s.solve(&mut direct).unwrap();
        s.add_diagonal(-mu);
        let err = |y: &[f64]| {
            let num: f64 = y.iter().zip(&x).map(|(a, b)| (a - b).powi(2)).sum();
            let den: f64 = x.iter().map(|a| a * a).sum();
            (num / den).sqrt()
        };
        // The condition number here is about 1e4: the direct solve is exact to rounding
        // times that.
        assert!(err(&direct) < 1e-9, "direct {}", err(&direct));
    }
}
