//! The linear system of one Newton iteration: the free degrees of freedom (3 per node, fixed
//! nodes eliminated), the lower triangle of the stiffness matrix in compressed columns (its
//! pattern built once per model from the elements' node sets), and its sparse Cholesky
//! factorisation with faer, the symbolic part computed once and reused by every iteration.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::Side;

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
    symbolic: Option<SymbolicLlt<usize>>,
    factor: Option<Llt<usize, f64>>,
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
        let mut free_of = vec![u32::MAX; 3 * nodes];
        let mut n = 0;
        for i in 0..nodes {
            if !fixed[i] {
                for c in 0..3 {
                    free_of[3 * i + c] = n as u32;
                    n += 1;
                }
            }
        }
        // Node neighbours (itself included), from every element's node set.
        let mut nbrs: Vec<Vec<u32>> = (0..nodes as u32).map(|i| vec![i]).collect();
        for e in elements {
            for &a in e {
                for &b in e {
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
        System {
            free_of,
            n,
            col_ptr,
            row_idx,
            values,
            symbolic: None,
            factor: None,
        }
    }

    /// Stored entries (the lower triangle).
    pub fn nonzeros(&self) -> usize {
        self.row_idx.len()
    }

    /// Sets every value to zero.
    pub fn clear(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Adds an element's dense Hessian `h` (3m × 3m, row-major) over its nodes `nodes`.
    /// A free node's three rows are consecutive in every column, so each (column, node) pair
    /// takes one binary search.
    pub fn add_element(&mut self, nodes: &[u32], h: &[f64]) {
        let m = 3 * nodes.len();
        for (ja, &b) in nodes.iter().enumerate() {
            for cb in 0..3 {
                let col = self.free_of[3 * b as usize + cb];
                if col == u32::MAX {
                    continue;
                }
                let (lo, hi) = (self.col_ptr[col as usize], self.col_ptr[col as usize + 1]);
                for (ia, &a) in nodes.iter().enumerate() {
                    let first = self.free_of[3 * a as usize];
                    if first == u32::MAX || (first as usize + 2) < col as usize {
                        continue;
                    }
                    // Rows of node a at or below the diagonal: from max(first, col).
                    let start = (first as usize).max(col as usize);
                    let Ok(k) = self.row_idx[lo..hi].binary_search(&start) else {
                        continue;
                    };
                    for ca in (start - first as usize)..3 {
                        self.values[lo + k + ca - (start - first as usize)] +=
                            h[(3 * ia + ca) * m + 3 * ja + cb];
                    }
                }
            }
        }
    }

    /// Adds `mu` to every diagonal entry.
    pub fn add_diagonal(&mut self, mu: f64) {
        for col in 0..self.n {
            // The first row of each column is its diagonal.
            self.values[self.col_ptr[col]] += mu;
        }
    }

    /// The diagonal entries.
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n).map(|c| self.values[self.col_ptr[c]]).collect()
    }

    /// y = A x for the symmetric matrix stored as its lower triangle.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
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

    /// Factorises the matrix (sparse Cholesky); the symbolic analysis is done on the first
    /// call and kept.
    pub fn factor(&mut self) -> Result<(), NotPositiveDefinite> {
        self.factor = None;
        if self.n == 0 {
            return Ok(());
        }
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        if self.symbolic.is_none() {
            self.symbolic =
                Some(SymbolicLlt::try_new(sym, Side::Lower).map_err(|_| NotPositiveDefinite)?);
        }
        let symbolic = self.symbolic.clone().ok_or(NotPositiveDefinite)?;
        let mat = SparseColMatRef::new(sym, &self.values);
        self.factor = Some(
            Llt::try_new_with_symbolic(symbolic, mat, Side::Lower)
                .map_err(|_| NotPositiveDefinite)?,
        );
        Ok(())
    }

    /// Solves A x = b with the last factorisation (b overwritten by x).
    pub fn solve_factored(&self, b: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        if self.n == 0 {
            return Ok(());
        }
        let llt = self.factor.as_ref().ok_or(NotPositiveDefinite)?;
        let mut rhs = faer::Mat::from_fn(self.n, 1, |i, _| b[i]);
        llt.solve_in_place(rhs.as_mut());
        for (i, v) in b.iter_mut().enumerate() {
            *v = rhs[(i, 0)];
        }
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
