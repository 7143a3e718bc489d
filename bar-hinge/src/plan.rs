//! The CPU solver's own element order and force layout.
//!
//! The model keeps its elements in mesh order (bar b is mesh edge b, face f is triangle f),
//! which is what its users index by. The step does better with another order:
//!
//! * **Node order.** Each kind of element is sorted by its smallest node index, and a thread
//!   that integrates nodes `a..b` computes the elements whose smallest node lies in `a..b`. So
//!   the forces a node gathers were mostly written by its own thread and are still in its cache;
//!   in mesh order a quarter of them came from the other core.
//! * **Chunks of [`W`] lanes.** Elements are computed [`W`] at a time ([`crate::lanes`]);
//!   each chunk stores its forces and normals in the [`Layout`] of the kernels that run:
//!   blocks of [`W`] x's, y's and z's (one vector store per coordinate, read by gathers),
//!   or `(x, y, z)` packed lane after lane (read by one 16-byte load per lane, for the
//!   kernels without gathers, which are slow on some cores).
//!
//! * **Nodes in fronts.** Where the input listed its vertices in no local order, the nodes
//!   themselves are renumbered in breadth-first fronts ([`crate::order::solver_order`]), so
//!   the step's speed does not depend on the order the input came in. Positions and
//!   velocities are copied into this order when a run of steps starts and back when it ends.
//!
//! Each node still sums its forces in [`Model::gather`]'s order, only read from where this
//! layout put them, so the step's results are the same bits as in mesh order.

use crate::coefficients::Coefficients;
use crate::lanes::{Layout, Line, L, W};
use crate::model::Model;
use crate::order::{inverse, ModelOrder};

/// Chunks of [`W`] needed for `n` elements.
pub fn chunks(n: usize) -> usize {
    n.div_ceil(W)
}

/// The order, the per-element data in that order (per chunk of [`W`], lane-major), and the
/// nodes' gather lists into the blocks.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    /// Internal node k is model node `node_of[k]`; every node index below is internal.
    pub node_of: Vec<u32>,
    /// Model node i is internal node `node_at[i]`.
    pub node_at: Vec<u32>,
    /// Positions of each chunk's faces' corners, corner-major (tail lanes repeat the last
    /// face), as float offsets (3 × the node index, what [`crate::lanes::Loads::vec3s`]
    /// takes); so are the bars' and creases' nodes below.
    pub face_nodes: Vec<[[u32; W]; 3]>,
    /// Rest angles of each chunk's faces.
    pub face_rest: Vec<[L; 3]>,
    /// Smallest node of each face (sorted).
    pub face_key: Vec<u32>,
    /// Internal bar k is model bar `bar_of[k]`.
    pub bar_of: Vec<u32>,
    /// End nodes of each chunk's bars.
    pub bar_nodes: Vec<[[u32; W]; 2]>,
    /// Rest lengths of each chunk's bars.
    pub bar_rest: Vec<L>,
    /// Smallest node of each bar (sorted).
    pub bar_key: Vec<u32>,
    /// Internal crease k is model crease `crease_of[k]`.
    pub crease_of: Vec<u32>,
    /// `[p1, p2, p3, p4]` of each chunk's creases.
    pub crease_nodes: Vec<[[u32; W]; 4]>,
    /// Float offsets of the x of each chunk's creases' two face normals in the normal blocks.
    pub crease_normals: Vec<[[u32; W]; 2]>,
    /// Smallest node of each crease (sorted).
    pub crease_key: Vec<u32>,
    /// Per chunk of [`W`] nodes, where its gather rows start in `gather` and how many there
    /// are (the longest list of its nodes).
    pub gather_rows: Vec<(u32, u32)>,
    /// Gather rows: lane i of row j of a node chunk is the float offset of the x of the j-th
    /// force node i gathers (where [`Model::gather`] has [`Model::NEGATE`], a bar's force on
    /// its second node, the offset of the bar's negated copy: every row is a plain sum);
    /// lists shorter than the row count are padded with [`Plan::pad`], a block of −0.0
    /// (adding −0.0 changes no sum, so the sums are exactly those of the lists in order).
    pub gather: Vec<[u32; W]>,
    /// First block of the creases' forces (the faces' come first, three blocks per chunk).
    pub crease_block: usize,
    /// First block of the bars' forces (after four blocks per crease chunk): two per bar
    /// chunk, the force on each bar's first node and its negation (the force on the second).
    pub bar_block: usize,
    /// The −0.0 block that pads the gather rows (the last block).
    pub pad: usize,
    /// Number of force blocks, the pad included.
    pub blocks: usize,
    /// How each block is stored (and so what the offsets above count).
    pub layout: Layout,
}

/// Per-element coefficients in the plan's order, per chunk.
#[derive(Clone, Debug, Default)]
pub struct PlanCoefficients {
    /// Bar stiffness.
    pub bar_k: Vec<L>,
    /// Bar damping.
    pub bar_c: Vec<L>,
    /// Crease stiffness.
    pub crease_k: Vec<L>,
    /// Crease target.
    pub crease_target: Vec<L>,
}

/// Float offset of lane `k % W`'s x in block `block` of `layout`.
fn offset(layout: Layout, block: usize, k: usize) -> u32 {
    (block * layout.lines() * W + layout.lane_offset(k % W)) as u32
}

/// Per chunk of `order` (tail lanes repeating the last element), `f` of each lane's model
/// element.
fn per_chunk<T: Copy + Default, const K: usize>(
    order: &[u32],
    f: impl Fn(usize) -> [T; K],
) -> Vec<[[T; W]; K]> {
    (0..chunks(order.len()))
        .map(|q| {
            let mut c = [[T::default(); W]; K];
            for l in 0..W {
                let e = order[(q * W + l).min(order.len() - 1)] as usize;
                for (j, v) in f(e).into_iter().enumerate() {
                    c[j][l] = v;
                }
            }
            c
        })
        .collect()
}

fn lanes_of(v: Vec<[[f32; W]; 1]>) -> Vec<L> {
    v.into_iter().map(|[x]| L(x)).collect()
}

impl Plan {
    /// The plan of `m`, its forces and normals stored in `layout`.
    pub fn new(m: &Model, layout: Layout) -> Plan {
        let ModelOrder {
            node_of,
            node_at,
            face_of,
            face_key,
            crease_of,
            crease_key,
            bar_of,
            bar_key,
        } = ModelOrder::of(m);
        // A node's position as a float offset (3 × its index here).
        let at = |i: u32| 3 * node_at[i as usize];
        let (face_at, bar_at, crease_at) =
            (inverse(&face_of), inverse(&bar_of), inverse(&crease_of));
        let crease_block = 3 * chunks(m.faces.len());
        let bar_block = crease_block + 4 * chunks(m.creases.len());
        let pad = bar_block + 2 * chunks(m.bars.len());
        let normal_at = |f: u32| {
            let k = face_at[f as usize] as usize;
            offset(layout, k / W, k)
        };
        // Model slot (Model::element_layout) → float offset here.
        let (crease_base, bar_base, _) = m.element_layout();
        let slot = |item: u32| -> u32 {
            let s = (item & !Model::NEGATE) as usize;
            let negated = item & Model::NEGATE != 0;
            debug_assert!(!negated || s >= bar_base, "only bar forces are negated");
            if s < crease_base {
                let k = face_at[s / 3] as usize;
                offset(layout, 3 * (k / W) + s % 3, k)
            } else if s < bar_base {
                let s = s - crease_base;
                let k = crease_at[s / 4] as usize;
                offset(layout, crease_block + 4 * (k / W) + s % 4, k)
            } else {
                let k = bar_at[s - bar_base] as usize;
                offset(layout, bar_block + 2 * (k / W) + negated as usize, k)
            }
        };
        let nodes = m.nodes();
        let mut gather_rows = Vec::with_capacity(chunks(nodes));
        let mut gather = Vec::new();
        for q in 0..chunks(nodes) {
            let list = |l: usize| {
                let i = q * W + l;
                if i < nodes {
                    m.gather.of(node_of[i] as usize)
                } else {
                    &[]
                }
            };
            let depth = (0..W).map(|l| list(l).len()).max().unwrap_or(0);
            gather_rows.push((gather.len() as u32, depth as u32));
            for j in 0..depth {
                let mut row = [offset(layout, pad, 0); W];
                for (l, r) in row.iter_mut().enumerate() {
                    if let Some(&item) = list(l).get(j) {
                        *r = slot(item);
                    }
                }
                gather.push(row);
            }
        }
        Plan {
            face_nodes: per_chunk(&face_of, |f| m.faces[f].map(at)),
            face_rest: per_chunk(&face_of, |f| m.face_rest_angles[f])
                .into_iter()
                .map(|c| c.map(L))
                .collect(),
            face_key,
            bar_nodes: per_chunk(&bar_of, |b| m.bars[b].map(at)),
            bar_rest: lanes_of(per_chunk(&bar_of, |b| [m.bar_rest[b]])),
            bar_of,
            bar_key,
            crease_nodes: per_chunk(&crease_of, |c| m.creases[c].map(at)),
            crease_normals: per_chunk(&crease_of, |c| m.crease_faces[c].map(normal_at)),
            crease_of,
            crease_key,
            gather_rows,
            gather,
            crease_block,
            bar_block,
            pad,
            blocks: pad + 1,
            layout,
            node_of,
            node_at,
        }
    }

    /// The coefficients `c` (model order) in this plan's order.
    pub fn coefficients(&self, c: &Coefficients) -> PlanCoefficients {
        let pick = |v: &[f32], order: &[u32]| lanes_of(per_chunk(order, |i| [v[i]]));
        PlanCoefficients {
            bar_k: pick(&c.bar_k, &self.bar_of),
            bar_c: pick(&c.bar_c, &self.bar_of),
            crease_k: pick(&c.crease_k, &self.crease_of),
            crease_target: pick(&c.crease_target, &self.crease_of),
        }
    }

    /// The normals' lines: one block per face chunk, and a line to spare (a
    /// [`Layout::Packed`] load of the last normal reads a float past it).
    pub fn normal_lines(&self) -> Vec<Line> {
        vec![Line::ZERO; self.face_nodes.len() * self.layout.lines() + 1]
    }

    /// The force blocks' lines, zero but for the −0.0 pad.
    pub fn force_lines(&self) -> Vec<Line> {
        let k = self.layout.lines();
        let mut b = vec![Line::ZERO; self.blocks * k];
        b[self.pad * k..].fill(Line([-0.0; W]));
        b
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
    start..end
}
