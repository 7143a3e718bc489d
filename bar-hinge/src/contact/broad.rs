//! The broad phase: which primitives are near enough to be worth a distance. A uniform grid
//! stored as a sorted list of (cell, element) entries: every element's box (inflated by
//! the reach) is entered in the cells it overlaps, then a query box looks up the cells it
//! overlaps by binary search. Building sorts the entries (`O(N log N)`, a few cells per
//! element: the cell is the mean element box's size); a query costs its cells' entries.
//! Nothing is `O(N²)`.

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

/// The grid over a list of boxes.
pub struct Grid {
    cell: f64,
    /// (cell key, element), sorted.
    entries: Vec<(u64, u32)>,
    boxes: Vec<Aabb>,
}

impl Grid {
    /// Cell index of a coordinate.
    fn index(&self, v: f64) -> i64 {
        ((v / self.cell).floor() as i64).clamp(-HALF + 1, HALF - 2)
    }

    fn key(i: i64, j: i64, k: i64) -> u64 {
        let f = |v: i64| (v + HALF) as u64;
        f(i) << 42 | f(j) << 21 | f(k)
    }

    /// The grid over `boxes` (element `e` is `boxes[e]`; non-finite boxes are left out).
    pub fn new(boxes: Vec<Aabb>) -> Grid {
        let finite: Vec<&Aabb> = boxes
            .iter()
            .filter(|b| b.lo.iter().chain(&b.hi).all(|v| v.is_finite()))
            .collect();
        let mean = finite.iter().map(|b| b.extent()).sum::<f64>() / finite.len().max(1) as f64;
        let mut g = Grid {
            cell: if mean > 0.0 { mean } else { 1.0 },
            entries: Vec::new(),
            boxes: Vec::new(),
        };
        let mut entries = Vec::with_capacity(4 * boxes.len());
        for (e, b) in boxes.iter().enumerate() {
            if !b.lo.iter().chain(&b.hi).all(|v| v.is_finite()) {
                continue;
            }
            let lo = b.lo.map(|v| g.index(v));
            let hi = b.hi.map(|v| g.index(v));
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        entries.push((Self::key(i, j, k), e as u32));
                    }
                }
            }
        }
        entries.sort_unstable();
        g.entries = entries;
        g.boxes = boxes;
        g
    }

    /// The elements whose boxes overlap `q`, each once, ascending, into `out` (cleared).
    pub fn query(&self, q: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        if !q.lo.iter().chain(&q.hi).all(|v| v.is_finite()) {
            return;
        }
        let lo = q.lo.map(|v| self.index(v));
        let hi = q.hi.map(|v| self.index(v));
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                // Cells along k are consecutive keys: one range per (i, j).
                let (a, b) = (Self::key(i, j, lo[2]), Self::key(i, j, hi[2]));
                let start = self.entries.partition_point(|e| e.0 < a);
                for &(key, e) in &self.entries[start..] {
                    if key > b {
                        break;
                    }
                    if self.boxes[e as usize].overlaps(q) {
                        out.push(e);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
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
    }
}
