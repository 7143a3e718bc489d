//! The scalar reference: each element's force, one element at a time in mesh order, from the
//! plain functions of [`crate::math::f32x`]. The parallel step ([`crate::CpuSolver`]) and the GPU
//! kernels are tested against these, bit for bit and within a stated tolerance.

use crate::math::f32x;
use crate::model::Model;
use glam::Vec3;

/// Guard below which a crease (length or wing height) is skipped for a step (model units).
pub const CREASE_GUARD: f32 = 1e-6;
/// Guard below which a face-angle term (a side at the corner) is skipped.
pub const FACE_GUARD: f32 = 1e-7;

/// Crease `i`'s step: updates its unwrapped θ from the face normals and returns the forces
/// on its four nodes `[p1, p2, p3, p4]`, or `None` when a guard skips it this step (θ is
/// then left as it was if the crease has collapsed to under [`CREASE_GUARD`]).
#[inline]
pub fn crease_forces(
    m: &Model,
    pos: &[Vec3],
    normals: &[Vec3],
    i: usize,
    k: f32,
    target: f32,
    theta: &mut f32,
) -> Option<[Vec3; 4]> {
    let [f1, f2] = m.crease_faces[i];
    f32x::crease_step(
        m.creases[i].map(|x| pos[x as usize]),
        normals[f1 as usize],
        normals[f2 as usize],
        k,
        target,
        theta,
        CREASE_GUARD,
    )
}

/// Bar `b`'s axial plus damping force on its first node (the second takes the opposite).
#[inline]
pub fn bar_force(m: &Model, pos: &[Vec3], vel: &[Vec3], b: usize, k: f32, c: f32) -> Vec3 {
    let [i, j] = m.bars[b].map(|x| x as usize);
    f32x::axial_force(pos[i], pos[j], m.bar_rest[b], k) + f32x::damping_force(vel[i], vel[j], c)
}

/// Face `f`'s unit normal from the positions.
#[inline]
pub fn face_normal(m: &Model, pos: &[Vec3], f: usize) -> Vec3 {
    let [a, b, c] = m.faces[f];
    f32x::face_normal(pos[a as usize], pos[b as usize], pos[c as usize])
}

/// Face-angle forces of face `f` on its three nodes (see [`f32x::face_angle_forces`]).
#[inline]
pub fn face_forces(m: &Model, pos: &[Vec3], f: usize, k: f32) -> [Vec3; 3] {
    let [a, b, c] = m.faces[f].map(|x| pos[x as usize]);
    f32x::face_angle_forces(a, b, c, m.face_rest_angles[f], k, FACE_GUARD).1
}

/// Gathers node `i`'s total force from the element-force array (laid out as
/// [`Model::element_layout`] says), in [`Model::gather`] order.
#[inline]
pub fn node_force(m: &Model, i: usize, forces: &[Vec3]) -> Vec3 {
    let mut f = Vec3::ZERO;
    for &item in m.gather.of(i) {
        let v = forces[(item & !Model::NEGATE) as usize];
        // f − v as f + (−v), the sign flipped without a branch (the same IEEE result; the
        // flag is data-dependent and would mispredict).
        let sign = item & Model::NEGATE;
        let flip = |x: f32| f32::from_bits(x.to_bits() ^ sign);
        f += Vec3::new(flip(v.x), flip(v.y), flip(v.z));
    }
    f
}
