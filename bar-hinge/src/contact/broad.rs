//! The broad phase: which primitives are near enough to be worth a distance. A uniform grid
//! stored as a sorted list of (cell, element) entries with a hash table from each occupied
//! cell to its run of entries: every element's box (inflated by the reach) is entered in the
//! cells it overlaps, then a query box looks up the cells it overlaps in the table. The cell
//! is the mean element box's size, so an element is in a few cells and a query of an
//! element's size looks up a few cells. Building sorts the entries (`O(N log N)`), a query
//! costs its cells' entries: `O(1)` lookups each. An element found in several of the
//! query's cells is reported from one of them only (the first cell both boxes share), so
//! nothing is deduplicated afterwards. Nothing is `O(N²)`.
//!
//! What a query returns is what lies within reach: on a sheet whose triangles are smaller
//! than the reach, that grows as (reach / spacing)² per element, a property of the
//! question and not of the grid.

/// Axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub lo: [f64; 3],
    /// Upper corner.
    pub hi: [f64; 3],
}

impl Aabb {
    /// The box of points.
    pub fn of(points: impl IntoIterator<Item = [f64; 3]>) -> Aabb {
        let mut b = Aabb {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for p in points {
            for c in 0..3 {
                b.lo[c] = b.lo[c].min(p[c]);
                b.hi[c] = b.hi[c].max(p[c]);
            }
        }
        b
    }

    /// Grown by `r` on every side.
    pub fn inflated(mut self, r: f64) -> Aabb {
        for c in 0..3 {
            self.lo[c] -= r;
            self.hi[c] += r;
        }
        self
    }

    /// The largest side.
    pub fn extent(&self) -> f64 {
        (0..3).map(|c| self.hi[c] - self.lo[c]).fold(0.0, f64::max)
    }

    /// Whether the two boxes overlap (touching counts).
    pub fn overlaps(&self, o: &Aabb) -> bool {
        (0..3).all(|c| self.lo[c] <= o.hi[c] && o.lo[c] <= self.hi[c])
    }
}

/// Cells per axis are packed in 21 bits each; coordinates beyond are clamped (the solver
/// reports divergence long before a model reaches 2²⁰ cells from its centre).
const HALF: i64 = 1 << 20;

/// Bits 29, 30, 31 of an entry's element: the entry's cell is the element's first along
/// x, y, z.
const FIRST: u32 = 29;

/// An empty slot of the cell table (no key reaches it: keys use 63 bits).
const EMPTY: u64 = u64::MAX;

/// The grid over a list of boxes.
pub struct Grid {
    /// 1 / the cell size.
    inv: f64,
    /// (cell key, element | [`FIRST`] bits), sorted.
    entries: Vec<(u64, u32)>,
    /// Open-addressed table of the occupied cells: (key, first entry, end of its entries).
    table: Vec<(u64, u32, u32)>,
    /// log₂ of the table's length.
    bits: u32,
    boxes: Vec<Aabb>,
}

impl Grid {
    /// Cell index of a coordinate.
    fn index(&self, v: f64) -> i64 {
        ((v * self.inv).floor() as i64).clamp(-HALF + 1, HALF - 2)
    }

    fn key(i: i64, j: i64, k: i64) -> u64 {
        let f = |v: i64| (v + HALF) as u64;
        f(i) << 42 | f(j) << 21 | f(k)
    }

    fn slot(&self, key: u64) -> usize {
        (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - self.bits)) as usize
    }

    fn finite(b: &Aabb) -> bool {
        b.lo.iter().chain(&b.hi).all(|v| v.is_finite())
    }

    /// The grid over `boxes` (element `e` is `boxes[e]`; non-finite boxes are left out).
    pub fn new(boxes: Vec<Aabb>) -> Grid {
        let (sum, n) = boxes
            .iter()
            .filter(|b| Self::finite(b))
            .fold((0.0, 0usize), |(s, n), b| (s + b.extent(), n + 1));
        let mean = sum / n.max(1) as f64;
        let mut g = Grid {
            inv: if mean > 0.0 { 1.0 / mean } else { 1.0 },
            entries: Vec::new(),
            table: Vec::new(),
            bits: 1,
            boxes: Vec::new(),
        };
        assert!(
            boxes.len() < 1 << FIRST,
            "the contact grid holds fewer than 2^29 elements"
        );
        let mut entries = Vec::with_capacity(4 * boxes.len());
        for (e, b) in boxes.iter().enumerate() {
            if !Self::finite(b) {
                continue;
            }
            let lo = b.lo.map(|v| g.index(v));
            let hi = b.hi.map(|v| g.index(v));
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        let first = (i == lo[0]) as u32
                            | ((j == lo[1]) as u32) << 1
                            | ((k == lo[2]) as u32) << 2;
                        entries.push((Self::key(i, j, k), e as u32 | first << FIRST));
                    }
                }
            }
        }
        entries.sort_unstable();
        let cells = entries.windows(2).filter(|w| w[0].0 != w[1].0).count() + 1;
        g.bits = (2 * cells).next_power_of_two().trailing_zeros().max(1);
        g.table = vec![(EMPTY, 0, 0); 1 << g.bits];
        let mut start = 0;
        while start < entries.len() {
            let key = entries[start].0;
            let end = start + entries[start..].partition_point(|e| e.0 == key);
            let mut s = g.slot(key);
            while g.table[s].0 != EMPTY {
                s = (s + 1) & (g.table.len() - 1);
            }
            g.table[s] = (key, start as u32, end as u32);
            start = end;
        }
        g.entries = entries;
        g.boxes = boxes;
        g
    }

    /// The entries of one cell.
    fn cell_entries(&self, key: u64) -> &[(u64, u32)] {
        let mut s = self.slot(key);
        loop {
            let (k, a, b) = self.table[s];
            if k == key {
                return &self.entries[a as usize..b as usize];
            }
            if k == EMPTY {
                return &[];
            }
            s = (s + 1) & (self.table.len() - 1);
        }
    }

    /// The elements whose boxes overlap `q`, each once, ascending, into `out` (cleared).
    pub fn query(&self, q: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        if !Self::finite(q) {
            return;
        }
        let lo = q.lo.map(|v| self.index(v));
        let hi = q.hi.map(|v| self.index(v));
        // Element `e` is reported from the first cell of the query that it occupies.
        let mut visit = |cell: [i64; 3], run: &[(u64, u32)]| {
            // The first shared cell along an axis is the query's first or the element's.
            let at_lo = (0..3).fold(0, |m, c| m | ((cell[c] == lo[c]) as u32) << c);
            for &(_, tagged) in run {
                let e = tagged & ((1 << FIRST) - 1);
                if (tagged >> FIRST | at_lo) == 7 && self.boxes[e as usize].overlaps(q) {
                    out.push(e);
                }
            }
        };
        let span: u64 = (0..3).map(|c| (hi[c] - lo[c] + 1) as u64).product();
        if span > self.table.len() as u64 {
            // A query larger than the occupied grid: walk the occupied cells instead.
            for &(key, a, b) in &self.table {
                if key == EMPTY {
                    continue;
                }
                let cell =
                    [key >> 42, key >> 21 & 0x1F_FFFF, key & 0x1F_FFFF].map(|v| v as i64 - HALF);
                if (0..3).all(|c| lo[c] <= cell[c] && cell[c] <= hi[c]) {
                    visit(cell, &self.entries[a as usize..b as usize]);
                }
            }
        } else {
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        visit([i, j, k], self.cell_entries(Self::key(i, j, k)));
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Rng;

    #[test]
    fn queries_find_exactly_the_overlapping_boxes() {
        let mut rng = Rng(3);
        let boxes: Vec<Aabb> = (0..500)
            .map(|_| {
                let p: [f64; 3] = std::array::from_fn(|_| 4.0 * rng.unit() - 2.0);
                let s = 0.3 * rng.unit() * rng.unit();
                Aabb::of([p, [p[0] + s, p[1] + 2.0 * s, p[2] + 0.5 * s]])
            })
            .collect();
        let grid = Grid::new(boxes.clone());
        let mut out = Vec::new();
        for _ in 0..200 {
            let p: [f64; 3] = std::array::from_fn(|_| 4.0 * rng.unit() - 2.0);
            let q = Aabb::of([p]).inflated(0.2 * rng.unit());
            grid.query(&q, &mut out);
            let brute: Vec<u32> = (0..boxes.len() as u32)
                .filter(|&e| boxes[e as usize].overlaps(&q))
                .collect();
            assert_eq!(out, brute);
        }
        // Queries larger than the occupied grid walk its cells instead: the same answer.
        for r in [1.0, 3.0, 100.0] {
            let q = Aabb::of([[0.5, -0.2, 0.1]]).inflated(r);
            grid.query(&q, &mut out);
            let brute: Vec<u32> = (0..boxes.len() as u32)
                .filter(|&e| boxes[e as usize].overlaps(&q))
                .collect();
            assert_eq!(out, brute, "query of radius {r}");
        }
    }
}
