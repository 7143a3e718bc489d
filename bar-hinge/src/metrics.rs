//! What a state measures, the same for every solver: per-node strain and the global error
//! (Origami Simulator's: the mean node strain, percent), the RMS fold-angle error, kinetic
//! energy, the largest speed, and the energies of the model.

use crate::coefficients::Coefficients;
use crate::math::f32x;
use crate::model::Model;
use crate::state::State;
use glam::Vec3;

/// Energies of the current state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    /// Σ ½ m v².
    pub kinetic: f64,
    /// Σ ½ k (l − l0)² over bars.
    pub axial: f64,
    /// Σ ½ k (θ − θ_target)² over creases.
    pub crease: f64,
    /// Σ ½ k_face (α − α0)² over face angles.
    pub face: f64,
}

impl Energy {
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.axial + self.crease + self.face
    }
}

/// Per-node strain of positions `pos`.
pub fn node_strain(m: &Model, pos: &[Vec3]) -> Vec<f32> {
    (0..m.nodes())
        .map(|i| {
            let list = m.node_bars.of(i);
            if list.is_empty() {
                return 0.0;
            }
            let s: f32 = list
                .iter()
                .map(|&item| {
                    let b = (item >> 1) as usize;
                    let [x, y] = m.bars[b];
                    let l = (pos[y as usize] - pos[x as usize]).length();
                    ((l - m.bar_rest[b]) / m.bar_rest[b]).abs()
                })
                .sum();
            s / list.len() as f32
        })
        .collect()
}

/// Energies of state `s` of model `m` with coefficients `c`.
pub fn energy(m: &Model, c: &Coefficients, s: &State) -> Energy {
    let mut e = Energy::default();
    for v in &s.vel {
        e.kinetic += 0.5 * v.length_squared() as f64;
    }
    for (b, &[i, j]) in m.bars.iter().enumerate() {
        e.axial += f32x::bar_energy(
            s.pos[i as usize],
            s.pos[j as usize],
            m.bar_rest[b],
            c.bar_k[b],
        ) as f64;
    }
    for (i, &th) in s.theta.iter().enumerate() {
        // θ of the current positions, on the branch of the last step's θ.
        let [p1, p2, p3, p4] = m.creases[i].map(|x| s.pos[x as usize]);
        let th = f32x::unwrap(f32x::fold_angle_of(p1, p2, p3, p4), th);
        let d = (th - c.crease_target[i]) as f64;
        e.crease += 0.5 * c.crease_k[i] as f64 * d * d;
    }
    for (f, idx) in m.faces.iter().enumerate() {
        let [a, b, cc] = idx.map(|x| s.pos[x as usize]);
        let ang = f32x::face_angles(a, b, cc);
        for (a, r) in ang.iter().zip(&m.face_rest_angles[f]) {
            let d = (a - r) as f64;
            e.face += 0.5 * c.face_k as f64 * d * d;
        }
    }
    e
}

/// Global error of positions `pos`: the mean node strain, in percent (Origami Simulator's
/// "global error").
pub fn global_error_percent(m: &Model, pos: &[Vec3]) -> f32 {
    mean_percent(&node_strain(m, pos))
}

/// The mean of per-node strains `strain`, in percent.
pub fn mean_percent(strain: &[f32]) -> f32 {
    100.0 * strain.iter().sum::<f32>() / strain.len().max(1) as f32
}

/// RMS difference, degrees, between each driven crease's θ and its target × `fold_percent`.
/// 0 for a model without driven creases.
pub fn fold_angle_rms_error_deg(m: &Model, theta: &[f32], fold_percent: f32) -> f64 {
    let n = theta.len().min(m.crease_target.len());
    if n == 0 {
        return 0.0;
    }
    let factor = fold_percent / 100.0;
    let s: f64 = theta
        .iter()
        .zip(&m.crease_target)
        .map(|(t, g)| ((t - g * factor) as f64).powi(2))
        .sum();
    (s / n as f64).sqrt().to_degrees()
}

/// Σ ½ m |v|² (every node has mass 1).
pub fn kinetic_energy(vel: &[Vec3]) -> f64 {
    vel.iter().map(|v| 0.5 * v.length_squared() as f64).sum()
}

/// The largest node speed.
pub fn max_speed(vel: &[Vec3]) -> f32 {
    vel.iter().map(|v| v.length()).fold(0.0, f32::max)
}
