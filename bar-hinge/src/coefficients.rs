//! The per-element coefficients a step multiplies by, derived from the model and the
//! parameters (stiffnesses, damping, targets × fold percent, Δt).

use crate::math::f32x;
use crate::model::{CreaseKind, Model};
use crate::params::Params;

/// Coefficients derived from the parameters, per element: what a step multiplies by.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Coefficients {
    /// Time step.
    pub dt: f32,
    /// Bar stiffness `EA / l0`.
    pub bar_k: Vec<f32>,
    /// Bar damping `2 ζ sqrt(k)`.
    pub bar_c: Vec<f32>,
    /// Crease stiffness `l0 · k_fold` or `l0 · k_facet` (or the edge's own).
    pub crease_k: Vec<f32>,
    /// Crease target × fold percent, radians.
    pub crease_target: Vec<f32>,
    /// Face stiffness.
    pub face_k: f32,
}

impl Coefficients {
    /// The coefficients of `model` at `p`.
    pub fn new(model: &Model, p: &Params) -> Coefficients {
        let factor = p.fold_percent / 100.0;
        Coefficients {
            dt: model.dt(p),
            bar_k: model
                .bar_rest
                .iter()
                .map(|&l| f32x::axial_stiffness(p.axial_stiffness, l))
                .collect(),
            bar_c: model
                .bar_rest
                .iter()
                .map(|&l| {
                    f32x::damping_coefficient(
                        p.damping,
                        f32x::axial_stiffness(p.axial_stiffness, l),
                    )
                })
                .collect(),
            crease_k: (0..model.creases.len())
                .map(|i| {
                    let k = model.crease_stiffness[i].unwrap_or(match model.crease_kind[i] {
                        CreaseKind::Fold => p.fold_stiffness,
                        CreaseKind::Facet => p.facet_stiffness,
                    });
                    model.crease_rest[i] * k
                })
                .collect(),
            crease_target: model.crease_target.iter().map(|&t| t * factor).collect(),
            face_k: p.face_stiffness,
        }
    }
}
