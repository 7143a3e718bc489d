//! A node order with locality, for the solvers' own layouts.
//!
//! A step reads, for every element, the positions of its nodes, and for every node, the
//! forces of its elements. Where neighbouring nodes have neighbouring indices those reads
//! stay within a few cache lines (and, on a GPU, within a few memory transactions per warp).
//! A mesh's node order is the input's, and an input's order can be anything: an SVG's
//! vertices come in drawing order (often all mountains, then all valleys), a FOLD file in
//! whatever order the program that wrote it kept. On a Miura-ori with its vertices shuffled,
//! the CPU step was 2× slower at 16,641 nodes and 4× slower at 263,169 than in grid order.
//!
//! [`solver_order`] keeps the input's order where it is already local and otherwise numbers
//! the nodes in breadth-first fronts ([`front_order`]), so that every run of consecutive
//! nodes is a strip of the sheet whatever the input's order. The solvers apply it inside their
//! own layouts only (the CPU solver's private plan, the GPU solver's buffers): every index
//! they take and return is the model's.

/// The node order the solvers use for a model with `nodes` nodes and `bars`: `order[k]` is
/// the node that comes k-th. The input's own order unless [`front_order`] at least halves
/// the mean index gap across a bar ([`mean_gap`]), the fronts otherwise.
///
/// Why a factor of two: a grid listed row by row is about as local as its fronts (the
/// 625-node Miura-ori of the benchmarks: gap 16.9 in rows, 15.5 in fronts), and there the
/// rows ran 13 % faster on two threads (a thread's share ends in one row rather than in one
/// front), so near-equal gaps keep the input's order. A badly ordered input is far from
/// that: a shuffled one has gaps of about a third of the node count, against about one front
/// length, and the SVG files Origami Simulator ships, numbered in drawing order, have 2 to 40
/// times the gap of their fronts (e.g. `huffmanTower.svg`: 456 against 8.8).
pub fn solver_order(nodes: usize, bars: &[[u32; 2]]) -> Vec<u32> {
    let fronts = front_order(nodes, bars);
    if mean_gap(bars, None) < 2.0 * mean_gap(bars, Some(&inverse(&fronts))) {
        (0..nodes as u32).collect()
    } else {
        fronts
    }
}

/// The mean of `|at[a] − at[b]|` over `bars` (`at`: each node's place in an order; `None`:
/// the identity). 0 with no bars.
pub fn mean_gap(bars: &[[u32; 2]], at: Option<&[u32]>) -> f64 {
    let place = |i: u32| at.map_or(i, |at| at[i as usize]) as f64;
    let sum: f64 = bars.iter().map(|&[a, b]| (place(a) - place(b)).abs()).sum();
    sum / bars.len().max(1) as f64
}

/// The nodes `0..nodes` in breadth-first fronts over the graph of `bars` (Cuthill–McKee):
/// each connected component from a pseudo-peripheral node (the far end of repeated
/// breadth-first searches), neighbours visited by increasing degree, components in the
/// order of their smallest node. `order[k]` is the node that comes k-th.
pub fn front_order(nodes: usize, bars: &[[u32; 2]]) -> Vec<u32> {
    let mut start = vec![0u32; nodes + 1];
    for &[a, b] in bars {
        start[a as usize + 1] += 1;
        start[b as usize + 1] += 1;
    }
    for i in 0..nodes {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut adj = vec![0u32; 2 * bars.len()];
    for &[a, b] in bars {
        for (x, y) in [(a, b), (b, a)] {
            adj[fill[x as usize] as usize] = y;
            fill[x as usize] += 1;
        }
    }
    let degree = |i: u32| start[i as usize + 1] - start[i as usize];
    for i in 0..nodes {
        adj[start[i] as usize..start[i + 1] as usize].sort_by_key(|&j| (degree(j), j));
    }
    let search = Search {
        start: &start,
        adj: &adj,
    };
    // Marks: u32::MAX never seen, 0 placed, anything else the trial search that saw it.
    let mut mark = vec![u32::MAX; nodes];
    let mut order = Vec::with_capacity(nodes);
    let mut trial = Vec::new();
    let mut pass = 0u32;
    for seed in 0..nodes as u32 {
        if mark[seed as usize] == 0 {
            continue;
        }
        // Pseudo-peripheral root: move to the smallest-degree node of the last level while
        // that makes the search deeper (a handful of searches).
        let mut root = seed;
        let mut depth = 0;
        for _ in 0..8 {
            trial.clear();
            pass += 1;
            let (last, levels) = search.run(root, pass, &mut mark, &mut trial);
            if levels <= depth {
                break;
            }
            depth = levels;
            root = *trial[last..]
                .iter()
                .min_by_key(|&&j| (degree(j), j))
                .unwrap_or(&root);
        }
        search.run(root, 0, &mut mark, &mut order);
    }
    order
}

/// Breadth-first search over a CSR graph.
struct Search<'a> {
    start: &'a [u32],
    adj: &'a [u32],
}

impl Search<'_> {
    /// Visits the nodes reachable from `root` that are not placed (mark 0) and not yet seen
    /// by this pass, marking them `pass` and appending them to `out` level by level. Returns
    /// where (in `out`) the last level starts and how many levels there are.
    fn run(&self, root: u32, pass: u32, mark: &mut [u32], out: &mut Vec<u32>) -> (usize, usize) {
        mark[root as usize] = pass;
        out.push(root);
        let (mut at, mut last, mut levels) = (out.len() - 1, out.len() - 1, 0);
        while at < out.len() {
            last = at;
            levels += 1;
            let end = out.len();
            for k in at..end {
                let i = out[k] as usize;
                for &j in &self.adj[self.start[i] as usize..self.start[i + 1] as usize] {
                    let m = &mut mark[j as usize];
                    if *m != pass && *m != 0 {
                        *m = pass;
                        out.push(j);
                    }
                }
            }
            at = end;
        }
        (last, levels)
    }
}

/// The order both solvers lay a model out in: nodes by [`solver_order`], each kind of element
/// by [`elements_by_node`]. `*_of[k]` is the model index of the k-th; `*_key[k]` its smallest
/// node's place.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelOrder {
    /// Nodes: `node_of[k]` is the model node at place k.
    pub node_of: Vec<u32>,
    /// Model node i's place: the inverse of `node_of`.
    pub node_at: Vec<u32>,
    /// Triangles.
    pub face_of: Vec<u32>,
    /// Smallest node place of each triangle, in `face_of` order (sorted).
    pub face_key: Vec<u32>,
    /// Creases.
    pub crease_of: Vec<u32>,
    /// Smallest node place of each crease (sorted).
    pub crease_key: Vec<u32>,
    /// Bars.
    pub bar_of: Vec<u32>,
    /// Smallest node place of each bar (sorted).
    pub bar_key: Vec<u32>,
}

impl ModelOrder {
    /// The order of `m`.
    pub fn of(m: &crate::model::Model) -> ModelOrder {
        let node_of = solver_order(m.nodes(), &m.bars);
        let node_at = inverse(&node_of);
        let (face_of, face_key) = elements_by_node(&m.faces, &node_at);
        let (crease_of, crease_key) = elements_by_node(&m.creases, &node_at);
        let (bar_of, bar_key) = elements_by_node(&m.bars, &node_at);
        ModelOrder {
            node_of,
            node_at,
            face_of,
            face_key,
            crease_of,
            crease_key,
            bar_of,
            bar_key,
        }
    }
}

/// Elements (each a list of model nodes) sorted by their smallest node in the order
/// `node_at` gives (model node → place), ties in model order: returns the element order
/// (`order[k]` is the model element that comes k-th) and each one's smallest place (sorted).
/// Both solvers lay their elements out this way, so the elements a run of nodes gathers from
/// are stored together.
pub fn elements_by_node<const K: usize>(
    elements: &[[u32; K]],
    node_at: &[u32],
) -> (Vec<u32>, Vec<u32>) {
    let key = |e: usize| {
        elements[e]
            .iter()
            .map(|&i| node_at[i as usize])
            .min()
            .unwrap_or(0)
    };
    let mut order: Vec<u32> = (0..elements.len() as u32).collect();
    order.sort_by_key(|&e| (key(e as usize), e));
    let keys = order.iter().map(|&e| key(e as usize)).collect();
    (order, keys)
}

/// The inverse of a permutation: `inverse(order)[order[k]] == k`.
pub fn inverse(order: &[u32]) -> Vec<u32> {
    let mut inv = vec![0u32; order.len()];
    for (k, &i) in order.iter().enumerate() {
        inv[i as usize] = k as u32;
    }
    inv
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Rng;

    /// Bars of an `nx × ny` grid (right and up neighbours, and one diagonal per cell), with
    /// the grid's nodes listed as `label[g]` for grid point g.
    fn grid(nx: usize, ny: usize, label: &[u32]) -> Vec<[u32; 2]> {
        let g = |i: usize, j: usize| label[j * nx + i];
        let mut bars = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                if i + 1 < nx {
                    bars.push([g(i, j), g(i + 1, j)]);
                }
                if j + 1 < ny {
                    bars.push([g(i, j), g(i, j + 1)]);
                }
                if i + 1 < nx && j + 1 < ny {
                    bars.push([g(i, j), g(i + 1, j + 1)]);
                }
            }
        }
        bars
    }

    fn shuffled(n: usize, seed: u64) -> Vec<u32> {
        let mut v: Vec<u32> = (0..n as u32).collect();
        let mut rng = Rng(seed);
        for i in (1..n).rev() {
            v.swap(i, (rng.unit() * (i + 1) as f64) as usize);
        }
        v
    }

    fn assert_permutation(order: &[u32], n: usize) {
        assert_eq!(order.len(), n);
        let mut seen = vec![false; n];
        for &i in order {
            assert!(!seen[i as usize], "node {i} twice");
            seen[i as usize] = true;
        }
    }

    /// Breadth-first distance from `root` over `bars`.
    fn distances(n: usize, bars: &[[u32; 2]], root: u32) -> Vec<usize> {
        let mut d = vec![usize::MAX; n];
        d[root as usize] = 0;
        let mut changed = true;
        while changed {
            changed = false;
            for &[a, b] in bars {
                for (x, y) in [(a, b), (b, a)] {
                    let (dx, dy) = (d[x as usize], d[y as usize]);
                    if dx != usize::MAX && dx + 1 < dy {
                        d[y as usize] = dx + 1;
                        changed = true;
                    }
                }
            }
        }
        d
    }

    #[test]
    fn fronts_are_breadth_first_levels_of_each_component() {
        // Two grids (one scrambled) and three isolated nodes, interleaved in index order.
        let n = 12 * 9 + 7 * 5 + 3;
        let labels = shuffled(n, 5);
        let mut bars = grid(12, 9, &labels[..108]);
        bars.extend(grid(7, 5, &labels[108..143]));
        let order = front_order(n, &bars);
        assert_permutation(&order, n);
        // Walk the order component by component: within one, the breadth-first distance from
        // its first node never decreases, and each component is one contiguous run.
        let mut k = 0;
        let mut sizes = Vec::new();
        while k < n {
            let d = distances(n, &bars, order[k]);
            let size = d.iter().filter(|&&x| x != usize::MAX).count();
            let run = &order[k..k + size];
            assert!(run.iter().all(|&i| d[i as usize] != usize::MAX));
            for w in run.windows(2) {
                assert!(d[w[0] as usize] <= d[w[1] as usize], "levels out of order");
            }
            sizes.push(size);
            k += size;
        }
        sizes.sort();
        assert_eq!(sizes, [1, 1, 1, 35, 108]);
    }

    #[test]
    fn fronts_start_at_a_far_corner() {
        // Listed row by row, a grid's fronts start at one of its corners (a pseudo-peripheral
        // node), not at node 0's neighbourhood in general: here node 0 is a middle node.
        let (nx, ny) = (9usize, 7usize);
        let mut labels: Vec<u32> = (0..(nx * ny) as u32).collect();
        labels.swap(0, 3 * nx + 4);
        let bars = grid(nx, ny, &labels);
        let order = front_order(nx * ny, &bars);
        let corners = [0, nx - 1, (ny - 1) * nx, ny * nx - 1].map(|g| labels[g]);
        assert!(corners.contains(&order[0]), "starts at {}", order[0]);
    }

    #[test]
    fn scrambled_input_gets_fronts_and_a_row_by_row_grid_keeps_its_order() {
        let (nx, ny) = (40usize, 30usize);
        let n = nx * ny;
        let rows: Vec<u32> = (0..n as u32).collect();
        let bars = grid(nx, ny, &rows);
        let row_gap = mean_gap(&bars, None);
        // Right, up and diagonal neighbours: (1 + 40 + 41) / 3 apart, a little less at the
        // borders.
        assert!((row_gap - 82.0 / 3.0).abs() < 1.0, "{row_gap}");
        let kept = solver_order(n, &bars);
        assert_eq!(kept, rows);

        // Its fronts are no better than half its rows' gap either way.
        let fronts = mean_gap(&bars, Some(&inverse(&front_order(n, &bars))));
        assert!(fronts > row_gap / 2.0, "{fronts}");

        let bars = grid(nx, ny, &shuffled(n, 9));
        let scrambled_gap = mean_gap(&bars, None);
        // A random order puts neighbours about n / 3 apart.
        assert!(scrambled_gap > n as f64 / 4.0, "{scrambled_gap}");
        let order = solver_order(n, &bars);
        assert_permutation(&order, n);
        let gap = mean_gap(&bars, Some(&inverse(&order)));
        // Fronts of a 40 × 30 grid are at most 2 × 30 nodes long (the diagonal bars make the
        // fronts L-shaped), so neighbours are at most about two fronts apart.
        assert!(gap < 2.0 * 60.0, "{gap}");
    }

    #[test]
    fn elements_sorted_by_their_smallest_place() {
        let node_at = [3, 0, 2, 1];
        let bars = [[0, 2], [1, 3], [0, 3], [2, 0]];
        // Smallest places: min(3, 2) = 2, min(0, 1) = 0, min(3, 1) = 1, 2 (tie with bar 0).
        let (order, keys) = elements_by_node(&bars, &node_at);
        assert_eq!(order, [1, 2, 0, 3]);
        assert_eq!(keys, [0, 1, 2, 2]);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(front_order(0, &[]).is_empty());
        assert_eq!(front_order(3, &[]), vec![0, 1, 2]);
        assert_eq!(solver_order(3, &[]), vec![0, 1, 2]);
        assert_eq!(mean_gap(&[], None), 0.0);
        // A path listed backwards and scrambled is numbered end to end.
        let bars = [[3, 1], [1, 4], [4, 0], [0, 2]];
        let order = front_order(5, &bars);
        assert!(
            order == [3, 1, 4, 0, 2] || order == [2, 0, 4, 1, 3],
            "{order:?}"
        );
        assert_eq!(inverse(&[2, 0, 1]), vec![1, 2, 0]);
    }
}
