//! Self-contact: a sheet of thickness `h` whose layers never pass through each other.
//!
//! ## The model
//!
//! Contact acts between primitives that are not neighbours in the mesh: a node against a
//! triangle ([`PairKind::VertexFace`]) and an edge against an edge ([`PairKind::EdgeEdge`]),
//! the four nodes of a pair all different. Pairs closer than `h` on the flat, unfolded sheet
//! are left out too: they are neighbours on the paper, kept apart by its own elasticity, and
//! with them gone nothing is within `h` in the rest state, so the flat sheet feels no contact
//! at all. A rest state that is already folded (a FOLD file's folded form given without its
//! crease pattern) has layers stacked within `h` that are no neighbours on the paper; the
//! rule leaves them out too, so they may pass through each other:
//! [`Contact::folded_rest_pairs`] lists them, and `origami` warns of them.
//!
//! Pairs across one crease's own two triangles are kept, although the issue that asked for
//! contact (#15) proposed leaving them out: left out, nothing stops a crease from folding
//! past flat, and then the triangles around it pass through each other (the explicit solver
//! on `birdBase.svg` did so at step 2,561, four crossing pairs; with them kept, none). Kept,
//! they are what stops a flat fold just short of 180°, as a real sheet's thickness does: a
//! wing node at distance `r` from its hinge stays about `h / (2r)` radians short.
//!
//! Each pair has the energy of [`barrier`]: zero at distances of `h` and beyond, growing
//! without bound as the distance falls to `h / 2` (the thickness offset of codimensional
//! IPC: half the thickness is the paper's incompressible core, the other half its
//! compliant surface), with stiffness `κ = stiffness · k_fold · h`
//! ([`ContactOptions::stiffness`]: at the default, a pair halfway into the barrier pushes
//! with about 2.4 `k_fold`, the order of a crease's own forces). Distances are classified
//! by their closest features and differentiated exactly to second order ([`distance`],
//! [`jet`]); the Hessian of each pair is projected to positive semidefinite.
//!
//! ## Intersection-free by construction
//!
//! Every motion a solver makes is first limited by continuous collision detection
//! ([`ccd`]): no pair's distance can reach `h / 2` along it. The candidates for that are
//! found by a broad phase over the boxes the primitives sweep ([`broad`], a uniform grid),
//! so a primitive that would cross another within one step is found even when it started
//! far from it.
//!
//! ## Counting crossings
//!
//! [`intersect::intersecting_pairs`] counts the vertex-disjoint triangles of any state that
//! pass through each other, contact on or off: the measure the tests and `origami fold
//! --json` report.

// Coordinates are indexed by axis (0..3) throughout, as in the implicit solver.
#![allow(clippy::needless_range_loop)]

pub mod barrier;
pub mod broad;
pub mod ccd;
pub mod distance;
pub mod explicit;
pub mod intersect;
pub mod jet;

use crate::model::Model;
pub use barrier::{Barrier, PairKind};
use broad::{Aabb, Grid};

/// Primitives per task of the pair search's parallel queries.
const CHUNK: usize = 512;

/// How many bars apart two primitives may be and still count as neighbours on the paper,
/// for [`Contact::folded_rest_pairs`].
pub const PAPER_NEIGHBOUR_HOPS: usize = 2;

/// Whether every point of `x` lies within `tol` of one plane (the plane through the first
/// point and normal to the largest cross product of two of its offsets from it; fewer than
/// three points, or all on a line, are planar).
fn planar(x: &[[f64; 3]], tol: f64) -> bool {
    use glam::DVec3;
    let Some(&o) = x.first() else {
        return true;
    };
    let d = |p: &[f64; 3]| DVec3::from(*p) - DVec3::from(o);
    let longest = |a: &DVec3, b: &DVec3| a.length_squared().total_cmp(&b.length_squared());
    let far = x.iter().map(d).max_by(longest).unwrap_or(DVec3::ZERO);
    let n = x
        .iter()
        .map(|p| far.cross(d(p)))
        .max_by(longest)
        .unwrap_or(DVec3::ZERO);
    if n == DVec3::ZERO {
        return true;
    }
    let n = n.normalize();
    x.iter().all(|p| n.dot(d(p)).abs() <= tol)
}

/// `f(k, chunk)` over the chunks of `size` items of `items`, results in chunk order: with
/// `parallel`, on the calling rayon pool (where there is more than one chunk), else on this
/// thread. The same results either way.
pub(crate) fn chunked<T: Sync, R: Send>(
    items: &[T],
    size: usize,
    parallel: bool,
    f: impl Fn(usize, &[T]) -> R + Sync + Send,
) -> Vec<R> {
    use rayon::prelude::*;
    if !parallel || items.len() <= size {
        return items
            .chunks(size)
            .enumerate()
            .map(|(k, c)| f(k, c))
            .collect();
    }
    items
        .par_chunks(size)
        .enumerate()
        .map(|(k, c)| f(k, c))
        .collect()
}

/// How contact is modelled. Every default is documented on its field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactOptions {
    /// The sheet thickness `h`, model units (the pattern scaled to radius 1). Default
    /// [`ContactOptions::DEFAULT_THICKNESS`].
    pub thickness: f64,
    /// `κ / (k_fold h)`. Default 1. A solver's κ follows its `k_fold` when its parameters
    /// change; with `k_fold = 0` the barrier has no force, and the step limits alone keep
    /// the layers apart.
    pub stiffness: f64,
}

impl ContactOptions {
    /// The default thickness: 0.25 % of the pattern's radius (0.35 mm on a 20 cm square,
    /// radius 141 mm: a thick paper; thin enough that a crane's twenty-odd layers stack to
    /// a few per cent of its size, and that the layers stacked where flaps meet at a
    /// vertex, each needing an angle of about `h / (2ρ)` at a distance `ρ` from it, leave
    /// the flapping bird within 10° of its contact-free fold: 11.8° at 0.4 %, the earlier
    /// default; 9.7° at 0.25 %).
    pub const DEFAULT_THICKNESS: f64 = 0.0025;

    /// The defaults.
    pub const DEFAULT: ContactOptions = ContactOptions {
        thickness: Self::DEFAULT_THICKNESS,
        stiffness: 1.0,
    };

    /// With thickness `h` (model units).
    pub fn with_thickness(mut self, h: f64) -> Self {
        self.thickness = h;
        self
    }

    /// With stiffness factor `s`.
    pub fn with_stiffness(mut self, s: f64) -> Self {
        self.stiffness = s;
        self
    }
}

impl Default for ContactOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// One contact pair: its kind, its nodes (the point or first edge first) and, for
/// edge–edge pairs, the mollifier's threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// What touches what.
    pub kind: PairKind,
    /// The four nodes.
    pub nodes: [u32; 4],
    /// [`barrier::mollifier_threshold`] (0 for vertex–face pairs).
    pub eps: f64,
}

/// The contact model of one mesh: its primitives, its exclusions and its barrier.
#[derive(Clone, Debug)]
pub struct Contact {
    /// The barrier.
    pub barrier: Barrier,
    faces: Vec<[u32; 3]>,
    edges: Vec<[u32; 2]>,
    rest: Vec<[f64; 3]>,
}

impl Contact {
    /// The contact model of `model` with the barrier `barrier` (model units).
    pub fn new(model: &Model, barrier: Barrier) -> Contact {
        Contact {
            barrier,
            faces: model.faces.clone(),
            edges: model.bars.clone(),
            rest: model.rest.iter().map(|p| p.as_dvec3().to_array()).collect(),
        }
    }

    /// The barrier of `options` for fold stiffness `k_fold`.
    pub fn barrier_of(options: &ContactOptions, k_fold: f64) -> Barrier {
        Barrier {
            thickness: options.thickness,
            stiffness: options.stiffness * k_fold * options.thickness,
        }
    }

    fn at(x: &[[f64; 3]], nodes: [u32; 4]) -> [[f64; 3]; 4] {
        nodes.map(|i| x[i as usize])
    }

    /// Whether a pair is left out (see the module doc).
    fn excluded(&self, kind: PairKind, nodes: [u32; 4]) -> bool {
        let rest = Self::at(&self.rest, nodes);
        let h = self.barrier.thickness;
        barrier::pair_squared_distance(kind, &rest) < h * h
    }

    fn pair(&self, kind: PairKind, nodes: [u32; 4]) -> Pair {
        let eps = match kind {
            PairKind::VertexFace => 0.0,
            PairKind::EdgeEdge => barrier::mollifier_threshold(&Self::at(&self.rest, nodes)),
        };
        Pair { kind, nodes, eps }
    }

    /// The pairs within `reach` of each other at `x`, or, with `motion` (`x` moving to
    /// `x + motion`), every pair whose swept boxes come within `reach`: all the pairs that
    /// can matter along that motion. Vertex–face pairs first, then edge–edge, each in
    /// ascending order. The queries run in parallel on the calling rayon pool (the global
    /// one, or the one a solver installs); the list does not depend on the threads.
    pub fn pairs(&self, x: &[[f64; 3]], motion: Option<&[[f64; 3]]>, reach: f64) -> Vec<Pair> {
        self.pairs_in(x, motion, reach, true)
    }

    /// [`Self::pairs`], in parallel on the calling pool or (`parallel` false) all on this
    /// thread: the same list.
    pub(crate) fn pairs_in(
        &self,
        x: &[[f64; 3]],
        motion: Option<&[[f64; 3]]>,
        reach: f64,
        parallel: bool,
    ) -> Vec<Pair> {
        self.pairs_kept(x, motion, reach, parallel, |kind, nodes| {
            !self.excluded(kind, nodes)
        })
    }

    /// The pairs that are close at the rest state but not neighbours on the paper: left out
    /// by the rule of the module doc (closer than `h` at rest), although they are layers
    /// stacked by a fold. Only a folded rest state has them: one of a FOLD file that gives
    /// a folded form without its crease pattern (`fold-spec/box.fold`, whose tucked flaps
    /// lie on the walls). On a flat rest state (every crease pattern) the list is empty by
    /// definition: there, being close at rest is being close on the paper. Elsewhere a pair
    /// counts as neighbours on the paper when a node of one primitive is at most
    /// [`PAPER_NEIGHBOUR_HOPS`] bars from a node of the other (a vertex within `h` of a
    /// triangle on a flat sheet is a corner's neighbour, or its neighbour's, unless the
    /// triangles are thinner than `h`). These pairs feel no contact, so their layers may
    /// pass through each other: `origami fold --contact` warns about them.
    pub fn folded_rest_pairs(&self) -> Vec<Pair> {
        if planar(&self.rest, 1e-6) {
            return Vec::new();
        }
        let mut adjacent = vec![Vec::new(); self.rest.len()];
        for &[a, b] in &self.edges {
            adjacent[a as usize].push(b);
            adjacent[b as usize].push(a);
        }
        let near_on_paper = |kind: PairKind, nodes: [u32; 4]| {
            let (from, to): (&[u32], &[u32]) = match kind {
                PairKind::VertexFace => (&nodes[..1], &nodes[1..]),
                PairKind::EdgeEdge => (&nodes[..2], &nodes[2..]),
            };
            let mut reached: Vec<u32> = from.to_vec();
            let mut ring = reached.clone();
            for _ in 0..PAPER_NEIGHBOUR_HOPS {
                let next: Vec<u32> = ring
                    .iter()
                    .flat_map(|&i| adjacent[i as usize].iter().copied())
                    .filter(|j| !reached.contains(j))
                    .collect();
                reached.extend(&next);
                ring = next;
            }
            to.iter().any(|j| reached.contains(j))
        };
        let h = self.barrier.thickness;
        self.pairs_kept(&self.rest, None, h, true, |kind, nodes| {
            self.excluded(kind, nodes) && !near_on_paper(kind, nodes)
        })
    }

    /// [`Self::pairs_in`] with the pairs `keep` accepts instead of those the rule keeps.
    fn pairs_kept(
        &self,
        x: &[[f64; 3]],
        motion: Option<&[[f64; 3]]>,
        reach: f64,
        parallel: bool,
        keep: impl Fn(PairKind, [u32; 4]) -> bool + Sync,
    ) -> Vec<Pair> {
        let end = |i: u32| -> [f64; 3] {
            let p = x[i as usize];
            match motion {
                Some(d) => std::array::from_fn(|c| p[c] + d[i as usize][c]),
                None => p,
            }
        };
        let sweep = |nodes: &[u32]| Aabb::of(nodes.iter().flat_map(|&i| [x[i as usize], end(i)]));
        // Within reach at `x` (without a motion; with one, every candidate counts).
        let near_enough = |kind: PairKind, nodes: [u32; 4]| {
            motion.is_some()
                || barrier::pair_squared_distance(kind, &Self::at(x, nodes)) < reach * reach
        };
        let faces = Grid::new(
            chunked(&self.faces, CHUNK, parallel, |_, c| {
                c.iter()
                    .map(|t| sweep(t).inflated(reach))
                    .collect::<Vec<_>>()
            })
            .concat(),
        );
        // Queries in chunks on the calling rayon pool, joined in order: the same list, in
        // the same order, on any number of threads.
        let vertices: Vec<u32> = (0..x.len() as u32).collect();
        let vf: Vec<Vec<Pair>> = chunked(&vertices, CHUNK, parallel, |_, chunk| {
            let (mut out, mut near) = (Vec::new(), Vec::new());
            for &v in chunk {
                faces.query(&sweep(&[v]), &mut near);
                for &f in &near {
                    let t = self.faces[f as usize];
                    if t.contains(&v) {
                        continue;
                    }
                    let nodes = [v, t[0], t[1], t[2]];
                    if near_enough(PairKind::VertexFace, nodes) && keep(PairKind::VertexFace, nodes)
                    {
                        out.push(self.pair(PairKind::VertexFace, nodes));
                    }
                }
            }
            out
        });
        // Two edges' boxes inflated by half the reach each overlap when they are within it.
        let boxes: Vec<Aabb> = chunked(&self.edges, CHUNK, parallel, |_, c| {
            c.iter()
                .map(|e| sweep(e).inflated(0.5 * reach))
                .collect::<Vec<_>>()
        })
        .concat();
        let edges = Grid::new(boxes.clone());
        let ee: Vec<Vec<Pair>> = chunked(&boxes, CHUNK, parallel, |k, chunk| {
            let (mut out, mut near) = (Vec::new(), Vec::new());
            for (j, b) in chunk.iter().enumerate() {
                let e = k * CHUNK + j;
                edges.query(b, &mut near);
                let [a0, a1] = self.edges[e];
                for &f in near.iter().filter(|&&f| f as usize > e) {
                    let [b0, b1] = self.edges[f as usize];
                    if a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1 {
                        continue;
                    }
                    let nodes = [a0, a1, b0, b1];
                    if near_enough(PairKind::EdgeEdge, nodes) && keep(PairKind::EdgeEdge, nodes) {
                        out.push(self.pair(PairKind::EdgeEdge, nodes));
                    }
                }
            }
            out
        });
        vf.into_iter().chain(ee).flatten().collect()
    }

    /// The barrier energy of `pairs` at `x`: infinite where one is within the core.
    pub fn energy(&self, x: &[[f64; 3]], pairs: &[Pair]) -> f64 {
        pairs
            .iter()
            .map(|p| barrier::pair_energy(p.kind, &Self::at(x, p.nodes), p.eps, &self.barrier))
            .sum()
    }

    /// The smallest distance of `pairs` at `x` (infinite when there is none).
    pub fn min_distance(&self, x: &[[f64; 3]], pairs: &[Pair]) -> f64 {
        pairs
            .iter()
            .map(|p| barrier::pair_squared_distance(p.kind, &Self::at(x, p.nodes)))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }

    /// The largest fraction of the motion `d` (per node) from `x` that keeps every pair of
    /// `pairs` out of the core ([`ccd::time_of_impact`]).
    pub fn max_step(&self, x: &[[f64; 3]], d: &[[f64; 3]], pairs: &[Pair]) -> f64 {
        pairs
            .iter()
            .map(|p| {
                ccd::time_of_impact(
                    p.kind,
                    &Self::at(x, p.nodes),
                    &Self::at(d, p.nodes),
                    self.barrier.core(),
                )
            })
            .fold(1.0, f64::min)
    }

    /// Each pair's energy jet at `x` where it is active (closer than `h`): the pair and
    /// its energy with gradient and Hessian. `None` when one is within the core.
    pub fn active(&self, x: &[[f64; 3]], pairs: &[Pair]) -> Option<Vec<(Pair, jet::Jet)>> {
        let mut out = Vec::new();
        for p in pairs {
            let j = barrier::pair_jet(p.kind, &Self::at(x, p.nodes), p.eps, &self.barrier)?;
            if j.v != 0.0 || j.g.iter().any(|&v| v != 0.0) {
                out.push((*p, j));
            }
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit squares (two triangles each) 0.05 apart, one above the other, and their
    /// contact model with thickness 0.02.
    fn two_sheets(gap: f64) -> (Model, Vec<[f64; 3]>) {
        let mut m = Model::default();
        let mut x = Vec::new();
        for z in [0.0, gap] {
            let base = x.len() as u32;
            for p in [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]] {
                x.push([p[0], p[1], z]);
            }
            m.faces.push([base, base + 1, base + 2]);
            m.faces.push([base, base + 2, base + 3]);
            for e in [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]] {
                m.bars.push([base + e[0], base + e[1]]);
            }
        }
        // At rest the sheets lie far apart: nothing is excluded for being near.
        m.rest = x
            .iter()
            .enumerate()
            .map(|(i, p)| glam::Vec3::new(p[0] as f32 + 5.0 * (i / 4) as f32, p[1] as f32, 0.0))
            .collect();
        (m, x)
    }

    /// A rest state that is folded (two sheets stacked 0.015 apart, closer than h = 0.02,
    /// and not joined by any bar) leaves their pairs out, and `folded_rest_pairs` lists
    /// exactly those: the pairs the same sheets would have with a flat rest. With the flat
    /// rest of `two_sheets` (side by side in one plane) there are none; and a pair whose
    /// primitives are joined within two bars counts as neighbours on the paper.
    #[test]
    fn folded_rest_pairs_are_the_stacked_layers_a_folded_rest_leaves_out() {
        let b = Barrier {
            thickness: 0.02,
            stiffness: 1.0,
        };
        let (flat, x) = two_sheets(0.015);
        let with_flat_rest = Contact::new(&flat, b);
        assert!(with_flat_rest.folded_rest_pairs().is_empty());
        let expected = with_flat_rest.pairs(&x, None, 0.02);
        let vf = expected.iter().filter(|p| p.kind == PairKind::VertexFace);
        assert_eq!(vf.count(), 12, "{expected:?}");
        let mut folded = flat.clone();
        folded.rest = x.iter().map(|p| glam::DVec3::from(*p).as_vec3()).collect();
        let c = Contact::new(&folded, b);
        assert!(
            c.pairs(&x, None, 0.02).is_empty(),
            "left out at a close rest"
        );
        let listed = c.folded_rest_pairs();
        let nodes = |v: &[Pair]| v.iter().map(|p| (p.kind, p.nodes)).collect::<Vec<_>>();
        assert_eq!(nodes(&listed), nodes(&expected));
        // Join each node to the one above it by a bar: every pair then has a node within
        // two bars of the other primitive's (up or down one, then along a sheet, where each
        // node is a bar from a node of every edge and triangle), so none is listed.
        folded.bars.extend((0..4).map(|i| [i, i + 4]));
        assert!(Contact::new(&folded, b).folded_rest_pairs().is_empty());
    }

    #[test]
    fn planarity_is_up_to_the_tolerance() {
        let sq = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        assert!(planar(&sq, 1e-12));
        let mut tilted = sq;
        tilted[2][2] = 1e-3;
        assert!(!planar(&tilted, 1e-6));
        assert!(planar(&tilted, 1e-2));
        assert!(planar(&sq[..2], 0.0), "two points lie in a plane");
    }

    #[test]
    fn pairs_are_found_by_distance_and_left_out_by_rule() {
        let (m, x) = two_sheets(0.015);
        let c = Contact::new(
            &m,
            Barrier {
                thickness: 0.02,
                stiffness: 1.0,
            },
        );
        let pairs = c.pairs(&x, None, 0.02);
        // Every node of one sheet against the triangles of the other it lies over: both for
        // the two nodes on the diagonal, one for the other two (6 per sheet); nothing within
        // one sheet (its pairs are far apart).
        let vf = pairs
            .iter()
            .filter(|p| p.kind == PairKind::VertexFace)
            .count();
        assert_eq!(vf, 12);
        for p in &pairs {
            let upper = p.nodes.map(|n| n >= 4);
            assert!(
                upper.iter().any(|&u| u) && upper.iter().any(|&u| !u),
                "{p:?}"
            );
        }
        assert!(c.min_distance(&x, &pairs) >= 0.015 - 1e-15);
        // Farther than h: none.
        let (m, x) = two_sheets(0.03);
        let c = Contact::new(
            &m,
            Barrier {
                thickness: 0.02,
                stiffness: 1.0,
            },
        );
        assert!(c.pairs(&x, None, 0.02).is_empty());
        // But a motion that brings them through each other finds them.
        let d: Vec<[f64; 3]> = (0..8)
            .map(|i| if i >= 4 { [0.0, 0.0, -0.06] } else { [0.0; 3] })
            .collect();
        let swept = c.pairs(&x, Some(&d), 0.02);
        assert!(!swept.is_empty());
        let t = c.max_step(&x, &d, &swept);
        // The core (0.01) is reached at t = (0.03 − 0.01) / 0.06 = ⅓.
        assert!(t > 0.0 && t < 1.0 / 3.0, "{t}");
    }
}
