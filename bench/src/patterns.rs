//! Pattern generators: Miura-ori with the exact rigid-folding targets, and a waterbomb
//! tessellation (non-rigid), at any size.

use bar_hinge::math::f64x;
use fold_io::{Assignment, CreasePattern, Edge};
use glam::DVec3;

/// A Miura-ori of `nx × ny` parallelograms with sides `a` (along y) and `b` (the zigzag),
/// acute sector angle `alpha`, folded to facet tilt `gamma` (radians), with its exact rigidly
/// folded shape (Schenk & Guest 2013).
#[derive(Clone, Debug)]
pub struct Miura {
    /// The flat crease pattern; every crease's `fold_angle` is its exact folded angle.
    pub pattern: CreasePattern,
    /// The exact folded node positions (same order as the pattern's vertices).
    pub folded: Vec<[f64; 3]>,
    /// The zigzag creases' fold angle magnitude, `2γ`.
    pub zigzag_angle: f64,
    /// The straight creases' fold angle magnitude ρ, `tan(ρ/2) = cos α · tan γ`.
    pub straight_angle: f64,
}

/// Node index of grid point (i, j) in a `(nx+1) × (ny+1)` grid.
fn node(i: usize, j: usize, ny: usize) -> usize {
    i * (ny + 1) + j
}

/// Builds the Miura-ori. Node (i, j), i = 0..=nx across the zigzags, j = 0..=ny along them,
/// lies flat at `(S0 i, a j + V0 (i mod 2))` with `S0 = b sin α`, `V0 = b cos α`, and folded
/// at `(S i, L j + V (i mod 2), H (j mod 2))` with `H = a sin α sin γ`,
/// `S = b cos γ tan α / sqrt(1 + cos²γ tan²α)`, `L = a sqrt(1 − sin²γ sin²α)`,
/// `V = b / sqrt(1 + cos²γ tan²α)`.
pub fn miura(nx: usize, ny: usize, a: f64, b: f64, alpha: f64, gamma: f64) -> Miura {
    let ta = alpha.tan();
    let cg = gamma.cos();
    let h = a * alpha.sin() * gamma.sin();
    let s = b * cg * ta / (1.0 + cg * cg * ta * ta).sqrt();
    let l = a * (1.0 - (gamma.sin() * alpha.sin()).powi(2)).sqrt();
    let v = b / (1.0 + cg * cg * ta * ta).sqrt();
    let (s0, v0) = (b * alpha.sin(), b * alpha.cos());
    let mut cp = CreasePattern {
        dimension: 2,
        frame_classes: vec!["creasePattern".into()],
        frame_attributes: vec!["2D".into()],
        ..Default::default()
    };
    let mut folded = Vec::new();
    for i in 0..=nx {
        for j in 0..=ny {
            cp.vertices
                .push([s0 * i as f64, a * j as f64 + v0 * (i % 2) as f64, 0.0]);
            folded.push([
                s * i as f64,
                l * j as f64 + v * (i % 2) as f64,
                h * (j % 2) as f64,
            ]);
        }
    }
    // Faces: parallelogram (i, j) has corners (i, j), (i+1, j), (i+1, j+1), (i, j+1).
    for i in 0..nx {
        for j in 0..ny {
            cp.faces.push(vec![
                node(i, j, ny),
                node(i + 1, j, ny),
                node(i + 1, j + 1, ny),
                node(i, j + 1, ny),
            ]);
        }
    }
    // The exact fold angle of a crease p3→p4 between faces with wings p1 (left) and p2,
    // measured on the folded shape.
    let fp = |k: usize| DVec3::from_array(folded[k]);
    let flat = |k: usize| DVec3::from_array(cp.vertices[k]);
    let mut edges = Vec::new();
    let mut add = |p3: usize, p4: usize, wings: Option<(usize, usize)>| {
        let (assignment, fold_angle) = match wings {
            None => (Assignment::Border, None),
            Some((w1, w2)) => {
                // Wing w1 must be on the left of p3→p4 in the flat pattern.
                let e = flat(p4) - flat(p3);
                let (w1, w2) = if e.cross(flat(w1) - flat(p3)).z > 0.0 {
                    (w1, w2)
                } else {
                    (w2, w1)
                };
                let th = f64x::fold_angle_of(fp(w1), fp(w2), fp(p3), fp(p4)).to_degrees();
                (
                    if th < 0.0 {
                        Assignment::Mountain
                    } else {
                        Assignment::Valley
                    },
                    Some(th),
                )
            }
        };
        edges.push(Edge {
            vertices: [p3, p4],
            assignment,
            fold_angle,
        });
    };
    // Zigzag edges (i, j)–(i+1, j).
    for j in 0..=ny {
        for i in 0..nx {
            let wings = (j > 0 && j < ny).then(|| (node(i, j + 1, ny), node(i, j - 1, ny)));
            add(node(i, j, ny), node(i + 1, j, ny), wings);
        }
    }
    // Straight edges (i, j)–(i, j+1).
    for i in 0..=nx {
        for j in 0..ny {
            let wings = (i > 0 && i < nx).then(|| (node(i + 1, j, ny), node(i - 1, j, ny)));
            add(node(i, j, ny), node(i, j + 1, ny), wings);
        }
    }
    cp.edges = edges;
    let straight_angle = 2.0 * (alpha.cos() * gamma.tan()).atan();
    Miura {
        pattern: cp,
        folded,
        zigzag_angle: 2.0 * gamma,
        straight_angle,
    }
}

/// A Miura-ori with about `nodes` nodes (a square grid of parallelograms, sides 1, α = 60°,
/// γ = 30°): the benchmarks' rigid pattern.
pub fn miura_with_nodes(nodes: usize) -> Miura {
    let n = ((nodes as f64).sqrt().round() as usize)
        .saturating_sub(1)
        .max(1);
    miura(n, n, 1.0, 1.0, 60f64.to_radians(), 30f64.to_radians())
}

/// Lists the pattern's vertices, and its edges, in a shuffled order (a fixed permutation per
/// `seed`): the same sheet as an input in no useful order (for the input-order benchmarks).
pub fn shuffle(cp: &mut CreasePattern, seed: u64) {
    let n = cp.vertices.len();
    let mut perm: Vec<usize> = (0..n).collect();
    let mut s = seed;
    for i in (1..n).rev() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let j = (s >> 33) as usize % (i + 1);
        perm.swap(i, j);
    }
    // perm[new] = old
    let mut inv = vec![0; n];
    for (new, &old) in perm.iter().enumerate() {
        inv[old] = new;
    }
    cp.vertices = perm.iter().map(|&o| cp.vertices[o]).collect();
    for e in &mut cp.edges {
        e.vertices = [inv[e.vertices[0]], inv[e.vertices[1]]];
    }
    for f in &mut cp.faces {
        for v in f {
            *v = inv[*v];
        }
    }
    // Shuffle the edge order too.
    let m = cp.edges.len();
    for i in (1..m).rev() {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let j = (s >> 33) as usize % (i + 1);
        cp.edges.swap(i, j);
    }
}
/// A grid of `n × n` waterbomb bases: in each unit cell the two diagonals are valleys and
/// the vertical midline a mountain; horizontal cell sides inside the sheet are mountains,
/// vertical ones facet creases. It cannot fold rigidly (the bases fight each other over the
/// shared sides): the benchmarks' non-rigid pattern. `(2n+1)(n+1) + n²` nodes.
#[allow(clippy::needless_range_loop)] // grid coordinates read better as indices
pub fn waterbomb(n: usize) -> CreasePattern {
    let mut cp = CreasePattern {
        dimension: 2,
        frame_classes: vec!["creasePattern".into()],
        frame_attributes: vec!["2D".into()],
        ..Default::default()
    };
    // Vertices: cell corners on a (2n+1) × (n+1) half-cell grid, plus cell centres.
    let cols = 2 * n + 1;
    let corner = |x: usize, y: usize| y * cols + x;
    for y in 0..=n {
        for x in 0..cols {
            cp.vertices.push([x as f64 * 0.5, y as f64, 0.0]);
        }
    }
    let mut centres = vec![vec![0usize; n]; n];
    for (y, row) in centres.iter_mut().enumerate() {
        for (x, c) in row.iter_mut().enumerate() {
            *c = cp.vertices.len();
            cp.vertices.push([x as f64 + 0.5, y as f64 + 0.5, 0.0]);
        }
    }
    let mut edges = Vec::new();
    let mut push = |a: usize, b: usize, asg: Assignment| {
        edges.push(Edge {
            vertices: [a, b],
            assignment: asg,
            fold_angle: asg.default_fold_angle(),
        });
    };
    // Horizontal lines (half-cell pieces): borders at the top and bottom, mountains inside.
    for y in 0..=n {
        for x in 0..cols - 1 {
            let asg = if y == 0 || y == n {
                Assignment::Border
            } else {
                Assignment::Mountain
            };
            push(corner(x, y), corner(x + 1, y), asg);
        }
    }
    for y in 0..n {
        // Vertical cell sides: borders at the left and right, else flat (F, a facet crease).
        for x in 0..=n {
            let asg = if x == 0 || x == n {
                Assignment::Border
            } else {
                Assignment::Flat
            };
            push(corner(2 * x, y), corner(2 * x, y + 1), asg);
        }
        for x in 0..n {
            let c = centres[y][x];
            // Diagonals: valleys; the vertical midline through the centre: mountain.
            push(corner(2 * x, y), c, Assignment::Valley);
            push(corner(2 * x + 2, y), c, Assignment::Valley);
            push(corner(2 * x, y + 1), c, Assignment::Valley);
            push(corner(2 * x + 2, y + 1), c, Assignment::Valley);
            push(corner(2 * x + 1, y), c, Assignment::Mountain);
            push(corner(2 * x + 1, y + 1), c, Assignment::Mountain);
        }
    }
    cp.edges = edges;
    cp
}

/// Rigid alignment (Kabsch, no scaling) of `a` onto `b`; returns the RMS distance after it.
pub fn rms_after_alignment(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let (r, ca, cb) = best_rigid_motion(a, b);
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            (r * (DVec3::from_array(*p) - ca) - (DVec3::from_array(*q) - cb)).length_squared()
        })
        .sum();
    (s / a.len() as f64).sqrt()
}

/// Rigid alignment (Kabsch, no scaling) of `a` onto `b`; returns the largest distance after
/// it.
pub fn max_distance_after_alignment(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let (r, ca, cb) = best_rigid_motion(a, b);
    a.iter()
        .zip(b)
        .map(|(p, q)| (r * (DVec3::from_array(*p) - ca) - (DVec3::from_array(*q) - cb)).length())
        .fold(0.0, f64::max)
}

/// The proper rotation R and centroids (ca, cb) minimising Σ |R (a_i − ca) − (b_i − cb)|²
/// over corresponding points.
pub fn best_rigid_motion(a: &[[f64; 3]], b: &[[f64; 3]]) -> (glam::DMat3, DVec3, DVec3) {
    let n = a.len() as f64;
    let ca = a.iter().fold(DVec3::ZERO, |s, p| s + DVec3::from_array(*p)) / n;
    let cb = b.iter().fold(DVec3::ZERO, |s, p| s + DVec3::from_array(*p)) / n;
    let mut h = glam::DMat3::ZERO;
    for (p, q) in a.iter().zip(b) {
        let x = DVec3::from_array(*p) - ca;
        let y = DVec3::from_array(*q) - cb;
        h += glam::DMat3::from_cols(x * y.x, x * y.y, x * y.z);
    }
    (kabsch_rotation(h), ca, cb)
}

/// Aligns point set `a` onto point set `b` without known correspondences (iterative closest
/// point from the identity, proper rotations only) and returns the symmetric Hausdorff
/// distance after it: the largest distance from any point of either set to the other set.
pub fn hausdorff_after_icp(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let nearest = |p: DVec3, set: &[DVec3]| {
        set.iter()
            .enumerate()
            .map(|(i, q)| (i, (p - *q).length()))
            .fold((0, f64::MAX), |x, y| if y.1 < x.1 { y } else { x })
    };
    let bs: Vec<DVec3> = b.iter().map(|p| DVec3::from_array(*p)).collect();
    let mut cur: Vec<DVec3> = a.iter().map(|p| DVec3::from_array(*p)).collect();
    for _ in 0..50 {
        let pairs: Vec<[f64; 3]> = cur
            .iter()
            .map(|p| bs[nearest(*p, &bs).0].to_array())
            .collect();
        let from: Vec<[f64; 3]> = cur.iter().map(|p| p.to_array()).collect();
        let (r, ca, cb) = best_rigid_motion(&from, &pairs);
        cur = cur.iter().map(|p| r * (*p - ca) + cb).collect();
    }
    let ab = cur.iter().map(|p| nearest(*p, &bs).1).fold(0.0, f64::max);
    let ba = bs.iter().map(|p| nearest(*p, &cur).1).fold(0.0, f64::max);
    ab.max(ba)
}

/// The rotation R maximising Σ yᵀ R x for the covariance H = Σ x yᵀ (columns H_j = Σ x y_j),
/// by Horn's quaternion method (the largest eigenvector of a symmetric 4×4, by power
/// iteration with a shift, which needs no SVD).
fn kabsch_rotation(h: glam::DMat3) -> glam::DMat3 {
    // s[i][j] = Σ x_i y_j.
    let s = |i: usize, j: usize| h.col(j)[i];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let shift: f64 = n
        .iter()
        .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut q = [1.0, 0.1, 0.01, 0.001];
    for _ in 0..2000 {
        let mut nq = [0.0; 4];
        for i in 0..4 {
            nq[i] = shift * q[i] + (0..4).map(|j| n[i][j] * q[j]).sum::<f64>();
        }
        let len = nq.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-300);
        q = nq.map(|x| x / len);
    }
    glam::DMat3::from_quat(glam::DQuat::from_xyzw(q[1], q[2], q[3], q[0]).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn miura_generator_is_exact() {
        let (alpha, gamma) = (55f64.to_radians(), 25f64.to_radians());
        let m = miura(4, 5, 1.0, 1.3, alpha, gamma);
        // Folded edge lengths equal the flat ones (rigid, isometric folding).
        for e in &m.pattern.edges {
            let [p, q] = e.vertices;
            let flat = (DVec3::from_array(m.pattern.vertices[p])
                - DVec3::from_array(m.pattern.vertices[q]))
            .length();
            let fold = (DVec3::from_array(m.folded[p]) - DVec3::from_array(m.folded[q])).length();
            assert!((flat - fold).abs() < 1e-12, "{flat} vs {fold}");
        }
        // The measured fold angles are the closed forms.
        for e in m.pattern.edges.iter().filter(|e| e.fold_angle.is_some()) {
            let th = e.fold_angle.unwrap().abs().to_radians();
            let [p, q] = e.vertices;
            // Zigzag edges join neighbouring columns; straight ones stay in a column.
            let zigzag = m.pattern.vertices[p][0] != m.pattern.vertices[q][0];
            let want = if zigzag {
                m.zigzag_angle
            } else {
                m.straight_angle
            };
            assert!(
                (th - want).abs() < 1e-9,
                "{} vs {}",
                th.to_degrees(),
                want.to_degrees()
            );
        }
        // Both assignments occur.
        assert!(m
            .pattern
            .edges
            .iter()
            .any(|e| e.assignment == Assignment::Mountain));
        assert!(m
            .pattern
            .edges
            .iter()
            .any(|e| e.assignment == Assignment::Valley));
    }

    #[test]
    fn alignment_recovers_a_rigid_motion() {
        let a: Vec<[f64; 3]> = (0..20)
            .map(|i| [(i as f64).sin(), (i as f64 * 0.7).cos(), i as f64 * 0.1])
            .collect();
        let r = glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 2.0);
        let b: Vec<[f64; 3]> = a
            .iter()
            .map(|p| (r * DVec3::from_array(*p) + DVec3::new(5.0, -1.0, 2.0)).to_array())
            .collect();
        assert!(rms_after_alignment(&a, &b) < 1e-9);
        let mut c = b.clone();
        c[0][0] += 1.0;
        assert!(rms_after_alignment(&a, &c) > 0.05);
    }
}
