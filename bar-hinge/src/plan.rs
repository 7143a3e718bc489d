//! The CPU solver's own element order and force layout.
//!
//! The model keeps its elements in mesh order (bar b is mesh edge b, face f is triangle f),
//! which is what its users index by. The step does better with another order:
//!
//! * **Node order.** Each kind of element is sorted by its smallest node index, and a thread
//!   that integrates nodes `a..b` computes the elements whose smallest node lies in `a..b`. So
//!   the forces a node gathers were mostly written by its own thread and are still in its cache;
//!   in mesh order a quarter of them came from the other core.
//! * **Blocks of [`W`] lanes.** Elements are computed [`W`] at a time ([`crate::lanes`]); their
//!   forces and normals are stored as blocks of [`W`] x's, [`W`] y's and [`W`] z's, one vector
//!   store per coordinate instead of one scalar store per lane and coordinate.
//!
//! Each node still sums its forces in [`Model::gather`]'s order, only read from where this
//! layout put them, so the step's results are the same bits as in mesh order.

use crate::lanes::{V, W};
use crate::model::Model;
use crate::solver::Coefficients;

/// Floats per block: [`W`] x's, then [`W`] y's, then [`W`] z's.
pub const BLOCK: usize = 3 * W;

/// Chunks of [`W`] needed for `n` elements.
pub fn chunks(n: usize) -> usize {
    n.div_ceil(W)
}

/// The order, the per-element data in that order, and the gather list into the blocks.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    /// Node indices of each face, internal order.
    pub faces: Vec<[u32; 3]>,
    /// Rest angles, internal order.
    pub face_rest: Vec<[f32; 3]>,
    /// Smallest node of each face (sorted).
    pub face_key: Vec<u32>,
    /// Internal bar k is model bar `bar_of[k]`.
    pub bar_of: Vec<u32>,
    /// End nodes, internal order.
    pub bars: Vec<[u32; 2]>,
    /// Rest lengths, internal order.
    pub bar_rest: Vec<f32>,
    /// Smallest node of each bar (sorted).
    pub bar_key: Vec<u32>,
    /// Internal crease k is model crease `crease_of[k]`.
    pub crease_of: Vec<u32>,
    /// `[p1, p2, p3, p4]`, internal order.
    pub creases: Vec<[u32; 4]>,
    /// Float offsets of the x of each crease's two face normals in the normal blocks.
    pub crease_normals: Vec<[u32; 2]>,
    /// Smallest node of each crease (sorted).
    pub crease_key: Vec<u32>,
    /// Per node, where its gather list starts in `gather` (one more entry than nodes).
    pub gather_offsets: Vec<u32>,
    /// Float offset of the x of each gathered force in the force blocks, with
    /// [`Model::NEGATE`] as in [`Model::gather`].
    pub gather: Vec<u32>,
    /// First block of the creases' forces (the faces' come first, three blocks per chunk).
    pub crease_block: usize,
    /// First block of the bars' forces (after four blocks per crease chunk).
    pub bar_block: usize,
    /// Number of force blocks.
    pub blocks: usize,
}

/// Per-element coefficients in the plan's order.
#[derive(Clone, Debug, Default)]
pub struct PlanCoefficients {
    /// Bar stiffness.
    pub bar_k: Vec<f32>,
    /// Bar damping.
    pub bar_c: Vec<f32>,
    /// Crease stiffness.
    pub crease_k: Vec<f32>,
    /// Crease target.
    pub crease_target: Vec<f32>,
}

/// Sorts `0..n` by `key`, ties in model order; returns the order and the sorted keys.
fn order_by(n: usize, key: impl Fn(usize) -> u32) -> (Vec<u32>, Vec<u32>) {
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by_key(|&i| (key(i as usize), i));
    let keys = order.iter().map(|&i| key(i as usize)).collect();
    (order, keys)
}

fn inverse(order: &[u32]) -> Vec<u32> {
    let mut inv = vec![0u32; order.len()];
    for (k, &i) in order.iter().enumerate() {
        inv[i as usize] = k as u32;
    }
    inv
}

/// Float offset of lane `k % W`'s x in block `block`.
fn offset(block: usize, k: usize) -> u32 {
    (block * BLOCK + k % W) as u32
}

impl Plan {
    /// The plan of `m`.
    pub fn new(m: &Model) -> Plan {
        let min = |s: &[u32]| s.iter().copied().min().unwrap_or(0);
        let (face_of, face_key) = order_by(m.faces.len(), |f| min(&m.faces[f]));
        let (bar_of, bar_key) = order_by(m.bars.len(), |b| min(&m.bars[b]));
        let (crease_of, crease_key) = order_by(m.creases.len(), |c| min(&m.creases[c]));
        let (face_at, bar_at, crease_at) =
            (inverse(&face_of), inverse(&bar_of), inverse(&crease_of));
        let crease_block = 3 * chunks(m.faces.len());
        let bar_block = crease_block + 4 * chunks(m.creases.len());
        let blocks = bar_block + chunks(m.bars.len());
        let normal_at = |f: u32| {
            let k = face_at[f as usize] as usize;
            offset(k / W, k)
        };
        // Model slot (Model::element_layout) → float offset here.
        let (crease_base, bar_base, _) = m.element_layout();
        let slot = |s: usize| -> u32 {
            if s < crease_base {
                let k = face_at[s / 3] as usize;
                offset(3 * (k / W) + s % 3, k)
            } else if s < bar_base {
                let s = s - crease_base;
                let k = crease_at[s / 4] as usize;
                offset(crease_block + 4 * (k / W) + s % 4, k)
            } else {
                let k = bar_at[s - bar_base] as usize;
                offset(bar_block + k / W, k)
            }
        };
        let gather = m
            .gather
            .items
            .iter()
            .map(|&item| slot((item & !Model::NEGATE) as usize) | (item & Model::NEGATE))
            .collect();
        Plan {
            faces: face_of.iter().map(|&f| m.faces[f as usize]).collect(),
            face_rest: face_of
                .iter()
                .map(|&f| m.face_rest_angles[f as usize])
                .collect(),
            face_key,
            bars: bar_of.iter().map(|&b| m.bars[b as usize]).collect(),
            bar_rest: bar_of.iter().map(|&b| m.bar_rest[b as usize]).collect(),
            bar_of,
            bar_key,
            creases: crease_of.iter().map(|&c| m.creases[c as usize]).collect(),
            crease_normals: crease_of
                .iter()
                .map(|&c| m.crease_faces[c as usize].map(normal_at))
                .collect(),
            crease_of,
            crease_key,
            gather_offsets: m.gather.offsets.clone(),
            gather,
            crease_block,
            bar_block,
            blocks,
        }
    }

    /// The coefficients `c` (model order) in this plan's order.
    pub fn coefficients(&self, c: &Coefficients) -> PlanCoefficients {
        let pick = |v: &[f32], order: &[u32]| order.iter().map(|&i| v[i as usize]).collect();
        PlanCoefficients {
            bar_k: pick(&c.bar_k, &self.bar_of),
            bar_c: pick(&c.bar_c, &self.bar_of),
            crease_k: pick(&c.crease_k, &self.crease_of),
            crease_target: pick(&c.crease_target, &self.crease_of),
        }
    }

    /// Node `i`'s gather list.
    #[inline(always)]
    pub fn gather_of(&self, i: usize) -> &[u32] {
        &self.gather[self.gather_offsets[i] as usize..self.gather_offsets[i + 1] as usize]
    }

    /// Blocks for the normals.
    pub fn normal_blocks(&self) -> usize {
        chunks(self.faces.len())
    }

    /// An empty block array of `n` blocks.
    pub fn zero_blocks(n: usize) -> Vec<V> {
        vec![V::ZERO; n]
    }
}

/// Thread `t` of `threads`'s elements (sorted by smallest node, `keys`) for its nodes
/// `nodes`: those whose key is in `nodes`, the ends rounded down to whole chunks of [`W`] so
/// that no chunk is shared; the last thread takes everything to the end.
pub fn element_range(
    keys: &[u32],
    nodes: std::ops::Range<usize>,
    t: usize,
    threads: usize,
) -> std::ops::Range<usize> {
    let at = |node: usize| {
        let k = keys.partition_point(|&key| (key as usize) < node);
        k - k % W
    };
    let start = if t == 0 { 0 } else { at(nodes.start) };
    let end = if t + 1 == threads {
        keys.len()
    } else {
        at(nodes.end)
    };
    start..end.max(start)
}
