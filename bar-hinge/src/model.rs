//! The bar-and-hinge model built from a mesh: normalisation, bars, creases, faces and the
//! per-node incidence lists (CSR) that both solvers gather from.

use crate::math::f64x;
use crease_mesh::{Assignment, Mesh};
use glam::{DVec3, Vec3};

/// Compressed per-node lists: node `i`'s items are `items[offsets[i]..offsets[i + 1]]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Csr {
    /// `n + 1` offsets.
    pub offsets: Vec<u32>,
    /// The flat list.
    pub items: Vec<u32>,
}

impl Csr {
    /// The lists of `n` nodes from `(node, item)` pairs, each node's items in the pairs'
    /// order.
    pub fn build(n: usize, pairs: &[(u32, u32)]) -> Csr {
        let mut counts = vec![0u32; n + 1];
        for &(node, _) in pairs {
            counts[node as usize + 1] += 1;
        }
        for i in 0..n {
            counts[i + 1] += counts[i];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; pairs.len()];
        for &(node, item) in pairs {
            let k = &mut fill[node as usize];
            items[*k as usize] = item;
            *k += 1;
        }
        Csr {
            offsets: counts,
            items,
        }
    }

    /// Node `i`'s items.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.items[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

/// Whether a crease is a mountain/valley fold or a facet crease: they take different
/// stiffnesses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CreaseKind {
    /// Mountain or valley: `k_fold`.
    Fold,
    /// Facet crease (`F`, `J`, added triangulation edges): `k_facet`.
    Facet,
}

/// Per-model options beyond the global parameters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelOptions {
    /// Crease stiffness (replacing `k_fold` or `k_facet`) per mesh edge, over the mesh's own
    /// ([`Mesh::edge_fold_stiffness`], from the file); `None` = the mesh's or the global
    /// value. Empty = none.
    pub edge_stiffness: Vec<Option<f32>>,
    /// Mesh vertices held fixed, besides those the mesh fixes ([`Mesh::vertex_fixed`], from
    /// the file).
    pub fixed: Vec<usize>,
}

/// The bar-and-hinge model: struct-of-arrays `f32` data with precomputed indices, the same
/// layout for the CPU solver and the GPU buffers.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Model {
    /// Rest and starting positions, normalised (centred, radius 1).
    pub rest: Vec<Vec3>,
    /// Nodes that never move.
    pub fixed: Vec<bool>,
    /// Bar end nodes: one bar per mesh edge, same index.
    pub bars: Vec<[u32; 2]>,
    /// Bar rest lengths.
    pub bar_rest: Vec<f32>,
    /// Crease nodes `[p1, p2, p3, p4]`: wings of face 1 and 2, then the crease p3→p4.
    pub creases: Vec<[u32; 4]>,
    /// Crease faces `[face 1, face 2]` (triangle indices).
    pub crease_faces: Vec<[u32; 2]>,
    /// Target angle at 100 %, radians.
    pub crease_target: Vec<f32>,
    /// Fold or facet.
    pub crease_kind: Vec<CreaseKind>,
    /// Rest length of the crease edge (its stiffness is `l0 · k`).
    pub crease_rest: Vec<f32>,
    /// Per-crease stiffness replacing the global `k_fold`/`k_facet`.
    pub crease_stiffness: Vec<Option<f32>>,
    /// The mesh edge of each crease.
    pub crease_edge: Vec<u32>,
    /// θ measured on the starting positions (0 from a flat sheet), in (−π, π]; see
    /// [`Model::initial_theta`] for the branch a solver starts on.
    pub crease_theta0: Vec<f32>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
    /// Rest interior angles of each triangle, at its three corners.
    pub face_rest_angles: Vec<[f32; 3]>,
    /// Per node: `bar << 1 | side` (side 0: the node is `bars[bar][0]`).
    pub node_bars: Csr,
    /// Per node: `crease << 2 | role` (role 0: p1, 1: p2, 2: p3, 3: p4).
    pub node_creases: Csr,
    /// Per node: `face << 2 | corner`.
    pub node_faces: Csr,
    /// Per node, everything it gathers in one list: indices into the element-force array
    /// laid out as [`Model::element_layout`] says, with [`Model::NEGATE`] set where the
    /// force is subtracted (a bar's second node). Order: bars, creases, faces, as in
    /// `node_bars`, `node_creases`, `node_faces`.
    pub gather: Csr,
    /// Normalisation: model = (x − center) · scale.
    pub center: DVec3,
    /// See `center`.
    pub scale: f64,
    /// Mesh edge → crease index.
    pub edge_crease: Vec<Option<u32>>,
}

/// Why a model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The mesh has no triangles.
    #[error("the mesh has no triangles: nothing to fold")]
    Empty,
    /// A bar has zero rest length.
    #[error("bar {bar} (mesh edge between vertices {a} and {b}) has zero length: merge coincident vertices (raise the merge tolerance)")]
    ZeroLength {
        /// The bar.
        bar: usize,
        /// Its vertices.
        a: usize,
        /// See `a`.
        b: usize,
    },
    /// Options name a vertex out of range.
    #[error("fixed vertex {0} is not a mesh vertex")]
    BadFixed(usize),
}

impl Model {
    /// Refuses crease targets for [`crate::Solver::set_crease_targets`] that are not one
    /// finite angle per crease.
    pub fn check_crease_targets(&self, targets: &[f32]) -> Result<(), crate::SolverError> {
        if targets.len() != self.creases.len() {
            return Err(crate::SolverError::BadTargets(format!(
                "{} targets for {} creases",
                targets.len(),
                self.creases.len()
            )));
        }
        if let Some(i) = targets.iter().position(|t| !t.is_finite()) {
            return Err(crate::SolverError::BadTargets(format!(
                "crease {i}'s target is {}",
                targets[i]
            )));
        }
        Ok(())
    }

    /// Builds the model from a mesh.
    pub fn new(mesh: &Mesh, options: &ModelOptions) -> Result<Model, ModelError> {
        if mesh.triangles.is_empty() {
            return Err(ModelError::Empty);
        }
        let pts: Vec<DVec3> = mesh
            .vertices
            .iter()
            .map(|p| DVec3::from_array(*p))
            .collect();
        let (lo, hi) = pts.iter().fold(
            (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let center = (lo + hi) / 2.0;
        let radius = pts
            .iter()
            .map(|p| (*p - center).length())
            .fold(0.0, f64::max);
        let scale = if radius > 0.0 { 1.0 / radius } else { 1.0 };
        let norm: Vec<DVec3> = pts.iter().map(|p| (*p - center) * scale).collect();
        let n = norm.len();
        let mut m = Model {
            rest: norm.iter().map(|p| p.as_vec3()).collect(),
            fixed: vec![false; n],
            center,
            scale,
            ..Default::default()
        };
        for (f, &fixed) in mesh.vertex_fixed.iter().enumerate().take(n) {
            m.fixed[f] = fixed;
        }
        for &f in &options.fixed {
            if f >= n {
                return Err(ModelError::BadFixed(f));
            }
            m.fixed[f] = true;
        }
        m.edge_crease = vec![None; mesh.edges.len()];
        for (i, e) in mesh.edges.iter().enumerate() {
            let [a, b] = e.vertices;
            let len = (norm[a] - norm[b]).length();
            if len <= 0.0 {
                return Err(ModelError::ZeroLength { bar: i, a, b });
            }
            m.bars.push([a as u32, b as u32]);
            m.bar_rest.push(len as f32);
            let Some(right) = e.right else { continue };
            let kind = match e.assignment {
                Assignment::Mountain | Assignment::Valley => CreaseKind::Fold,
                Assignment::Flat | Assignment::Join => CreaseKind::Facet,
                Assignment::Border | Assignment::Unassigned | Assignment::Cut => continue,
            };
            let Some(target) = e.target else { continue };
            let wing = |t: usize| {
                mesh.triangles[t]
                    .iter()
                    .copied()
                    .find(|&v| v != a && v != b)
                    .unwrap_or(a)
            };
            let (p1, p2) = (wing(e.left), wing(right));
            let target = (target.to_radians()) as f32;
            let theta0 = f64x::fold_angle_of(norm[p1], norm[p2], norm[a], norm[b]);
            m.edge_crease[i] = Some(m.creases.len() as u32);
            m.creases.push([p1 as u32, p2 as u32, a as u32, b as u32]);
            m.crease_faces.push([e.left as u32, right as u32]);
            m.crease_target.push(target);
            m.crease_kind.push(kind);
            m.crease_rest.push(len as f32);
            let own = mesh.edge_fold_stiffness.get(i).copied().flatten();
            m.crease_stiffness.push(
                options
                    .edge_stiffness
                    .get(i)
                    .copied()
                    .flatten()
                    .or(own.map(|k| k as f32)),
            );
            m.crease_edge.push(i as u32);
            m.crease_theta0.push(theta0 as f32);
        }
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| norm[i]);
            let ang = f64x::face_angles(a, b, c);
            m.faces.push(t.map(|i| i as u32));
            m.face_rest_angles.push(ang.map(|x| x as f32));
        }
        let mut pairs = Vec::new();
        for (i, b) in m.bars.iter().enumerate() {
            pairs.push((b[0], (i as u32) << 1));
            pairs.push((b[1], (i as u32) << 1 | 1));
        }
        m.node_bars = Csr::build(n, &pairs);
        pairs.clear();
        for (i, c) in m.creases.iter().enumerate() {
            for (role, &node) in c.iter().enumerate() {
                pairs.push((node, (i as u32) << 2 | role as u32));
            }
        }
        m.node_creases = Csr::build(n, &pairs);
        pairs.clear();
        for (i, f) in m.faces.iter().enumerate() {
            for (corner, &node) in f.iter().enumerate() {
                pairs.push((node, (i as u32) << 2 | corner as u32));
            }
        }
        m.node_faces = Csr::build(n, &pairs);
        m.gather = m.build_gather();
        Ok(m)
    }

    /// Bit 31 of a [`Model::gather`] item: subtract the force.
    pub const NEGATE: u32 = 0x8000_0000;

    /// The model's element-force layout, which [`Model::gather`] items index: `(crease_base,
    /// bar_base, len)`: face f's corner k at `3f + k`, crease c's role r at `crease_base + 4c +
    /// r`, bar b's force on its first node at `bar_base + b`. Each solver maps it onto its own
    /// arrays (the CPU solver's force blocks, the GPU solver's three force buffers).
    pub fn element_layout(&self) -> (usize, usize, usize) {
        let crease_base = 3 * self.faces.len();
        let bar_base = crease_base + 4 * self.creases.len();
        (crease_base, bar_base, bar_base + self.bars.len())
    }

    fn build_gather(&self) -> Csr {
        let (cb, bb, _) = self.element_layout();
        let mut offsets = Vec::with_capacity(self.nodes() + 1);
        let mut items = Vec::new();
        offsets.push(0);
        for i in 0..self.nodes() {
            for &item in self.node_bars.of(i) {
                let b = (bb as u32) + (item >> 1);
                items.push(if item & 1 == 1 { b | Self::NEGATE } else { b });
            }
            for &item in self.node_creases.of(i) {
                items.push(cb as u32 + 4 * (item >> 2) + (item & 3));
            }
            for &item in self.node_faces.of(i) {
                items.push(3 * (item >> 2) + (item & 3));
            }
            offsets.push(items.len() as u32);
        }
        Csr { offsets, items }
    }

    /// The θ a solver starts from at `fold_percent`: the measured angle, except that a
    /// crease folded flat (within 1e-4 rad of ±π, where both branches read the same) takes
    /// the branch nearest its target × percent, so a flat-folded valley starts at +π and a
    /// mountain at −π.
    pub fn initial_theta(&self, fold_percent: f32) -> Vec<f32> {
        let pi = std::f32::consts::PI;
        self.crease_theta0
            .iter()
            .zip(&self.crease_target)
            .map(|(&th, &t)| {
                let goal = t * fold_percent / 100.0;
                if th.abs() > pi - 1e-4 && goal != 0.0 {
                    pi * goal.signum()
                } else {
                    th
                }
            })
            .collect()
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.rest.len()
    }

    /// The shortest bar's rest length.
    pub fn min_bar(&self) -> f32 {
        self.bar_rest.iter().copied().fold(f32::MAX, f32::min)
    }

    /// The time step for these parameters: `Δt = 0.9 / (2π ω_max)`, `ω_max = sqrt(EA / l0_min)`
    /// (mass 1; the shortest bar sets it).
    pub fn dt(&self, params: &crate::params::Params) -> f32 {
        let w = (params.axial_stiffness as f64 / self.min_bar() as f64).sqrt();
        (0.9 / (2.0 * std::f64::consts::PI * w)) as f32
    }

    /// Model coordinates back to the input's units and frame.
    pub fn to_input(&self, p: Vec3) -> [f64; 3] {
        (p.as_dvec3() / self.scale + self.center).to_array()
    }
}
