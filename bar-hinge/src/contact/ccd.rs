//! Continuous collision detection by additive conservative advancement (Li et al. 2021,
//! "Codimensional Incremental Potential Contact", §4): how far along a linear motion a pair
//! can go before its distance falls to the barrier's core.
//!
//! The pair's distance cannot shrink faster than `l = |p₀| + max |pᵢ|` per unit of the step
//! (the largest relative speed of the two primitives' points, the pair's common translation
//! removed first), so advancing by `0.9 · gap / l` is always safe; repeated from each new
//! position, this needs nothing but distances: no root finding, nothing that breaks when
//! the primitives are parallel, coplanar or degenerate. It stops where the gap has fallen
//! to [`KEEP`] of its starting value (a real approach: the barrier takes over from there),
//! or at the whole step.

use super::barrier::{pair_squared_distance, PairKind};

/// The fraction of the starting gap (distance minus core) a step may close.
pub const KEEP: f64 = 0.1;

/// Advancement steps before giving up (the fraction reached so far is still safe).
const MAX_ROUNDS: usize = 10_000;

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The largest `t ∈ [0, 1]` found such that moving the pair's nodes from `x` to `x + t p`
/// keeps its distance above `core` all along (and its gap at least [`KEEP`] of the
/// start's at `t`, unless `t = 1`). 0 when the pair already is within the core.
pub fn time_of_impact(kind: PairKind, x: &[[f64; 3]; 4], p: &[[f64; 3]; 4], core: f64) -> f64 {
    let mean: [f64; 3] = std::array::from_fn(|c| 0.25 * (p[0][c] + p[1][c] + p[2][c] + p[3][c]));
    let rel: [[f64; 3]; 4] = std::array::from_fn(|a| std::array::from_fn(|c| p[a][c] - mean[c]));
    let speed = rel.map(norm);
    let l = match kind {
        PairKind::VertexFace => speed[0] + speed[1].max(speed[2]).max(speed[3]),
        PairKind::EdgeEdge => speed[0].max(speed[1]) + speed[2].max(speed[3]),
    };
    let gap_at = |t: f64| {
        let y: [[f64; 3]; 4] =
            std::array::from_fn(|a| std::array::from_fn(|c| x[a][c] + t * rel[a][c]));
        pair_squared_distance(kind, &y).sqrt() - core
    };
    let start = gap_at(0.0);
    if start <= 0.0 {
        return 0.0;
    }
    if l == 0.0 {
        return 1.0;
    }
    let mut t = 0.0;
    let mut gap = start;
    for _ in 0..MAX_ROUNDS {
        let step = 0.9 * gap / l;
        if t + step >= 1.0 {
            return 1.0;
        }
        t += step;
        gap = gap_at(t);
        if gap < KEEP * start {
            return t;
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRI: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    fn vertex_face(p: [f64; 3]) -> [[f64; 3]; 4] {
        [p, TRI[0], TRI[1], TRI[2]]
    }

    #[test]
    fn a_point_passing_through_a_triangle_in_one_step_is_caught() {
        // From 0.5 above to 0.5 below, through the interior: the plane is reached at t = ½,
        // the core (0.01) at t = 0.49.
        let x = vertex_face([0.2, 0.2, 0.5]);
        let mut p = [[0.0; 3]; 4];
        p[0] = [0.0, 0.0, -1.0];
        let t = time_of_impact(PairKind::VertexFace, &x, &p, 0.01);
        assert!(t > 0.0 && t < 0.49, "{t}");
        // The state at t is safe, and the pair really was closing: at t the gap is at most
        // KEEP of the start's.
        let z = 0.5 - t;
        assert!(z > 0.01 && z - 0.01 <= KEEP * 0.49 + 1e-12, "{z}");
        // Moving the triangle instead of the point: the same answer.
        let mut q = [[0.0; 3]; 4];
        for a in 1..4 {
            q[a] = [0.0, 0.0, 1.0];
        }
        let u = time_of_impact(PairKind::VertexFace, &x, &q, 0.01);
        assert!((u - t).abs() < 1e-12, "{u} {t}");
    }

    #[test]
    fn an_edge_sweeping_through_another_is_caught() {
        // Edge 0–1 along x at y = −1, swept to y = +1 across edge 2–3 along y at x = 0.5.
        let x = [
            [0.0, -1.0, 0.0],
            [1.0, -1.0, 0.0],
            [0.5, -0.5, 0.0],
            [0.5, 0.5, 0.0],
        ];
        let mut p = [[0.0; 3]; 4];
        p[0] = [0.0, 2.0, 0.0];
        p[1] = [0.0, 2.0, 0.0];
        let t = time_of_impact(PairKind::EdgeEdge, &x, &p, 0.02);
        // The edges meet at t = ¼ (y = −0.5): stopped before, short of the core.
        assert!(t > 0.0 && t < 0.25 - 0.01, "{t}");
        let y: [[f64; 3]; 4] =
            std::array::from_fn(|a| std::array::from_fn(|c| x[a][c] + t * p[a][c]));
        assert!(pair_squared_distance(PairKind::EdgeEdge, &y).sqrt() > 0.02);
    }

    #[test]
    fn parallel_layers_sliding_at_the_thickness_are_not_a_hit() {
        // A point 0.1 above the triangle (the thickness; core 0.05) sliding sideways along
        // it, and parallel edges sliding along each other at 0.1.
        let x = vertex_face([0.1, 0.1, 0.1]);
        let mut p = [[0.0; 3]; 4];
        p[0] = [0.6, 0.2, 0.0];
        assert_eq!(time_of_impact(PairKind::VertexFace, &x, &p, 0.05), 1.0);
        let e = [
            [0.0, 0.0, 0.1],
            [1.0, 0.0, 0.1],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
        ];
        let mut p = [[0.0; 3]; 4];
        p[0] = [0.7, 0.0, 0.0];
        p[1] = [0.7, 0.0, 0.0];
        assert_eq!(time_of_impact(PairKind::EdgeEdge, &e, &p, 0.05), 1.0);
        // Coplanar and degenerate: a triangle collapsed to a segment, the point moving in
        // its line toward it, stops short of it.
        let x = [
            [-1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
        ];
        let mut p = [[0.0; 3]; 4];
        p[0] = [2.0, 0.0, 0.0];
        let t = time_of_impact(PairKind::VertexFace, &x, &p, 0.05);
        assert!(t > 0.0 && t < 0.5 - 0.025, "{t}");
    }

    #[test]
    fn a_pair_within_the_core_cannot_move() {
        let x = vertex_face([0.2, 0.2, 0.01]);
        let mut p = [[0.0; 3]; 4];
        p[0] = [0.0, 0.0, 1.0];
        assert_eq!(time_of_impact(PairKind::VertexFace, &x, &p, 0.05), 0.0);
    }
}
