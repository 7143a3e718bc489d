//! The implicit solver's math: its energy's negative gradient is the explicit solver's force,
//! its Hessians are the derivatives of that gradient, its projected blocks are positive
//! semidefinite; and its solves: a single-crease cantilever against the hinge's analytic
//! rotation, a prescribed displacement against its reaction, quadratic convergence, and a
//! singular system that still gives a finite state.

use bar_hinge::implicit::elements::*;
use bar_hinge::implicit::real::V3;
use bar_hinge::math::f64x;
use bar_hinge::{ImplicitOptions, ImplicitSolver, Loads, Model, ModelOptions, Params, Solver};
use crease_mesh::{build_mesh, MeshOptions};
use glam::DVec3;

/// A small deterministic generator (xorshift), uniform in [−1, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
    fn point(&mut self) -> [f64; 3] {
        [self.next(), self.next(), self.next()]
    }
}

/// A crease p1, p2 (wings), p3 → p4 folded by a random angle with a random distortion.
fn random_crease(r: &mut Rng) -> [[f64; 3]; 4] {
    let fold = 2.5 * r.next();
    let (s, c) = fold.sin_cos();
    let jiggle = |r: &mut Rng, p: [f64; 3]| p.map(|x| x + 0.05 * r.next());
    [
        jiggle(r, [-0.3, 0.6, 0.0]),
        jiggle(r, [0.4 * c, -0.7 * c, 0.7 * s]),
        jiggle(r, [0.0, 0.0, 0.0]),
        jiggle(r, [1.0, 0.1, 0.0]),
    ]
}

fn close(a: DVec3, b: DVec3, rel: f64) -> bool {
    (a - b).length() <= rel * a.length().max(b.length()).max(1e-12)
}

#[test]
fn gradients_are_the_explicit_forces() {
    let mut r = Rng(0x5eed);
    for _ in 0..200 {
        // Bars.
        let (p, q) = (r.point(), r.point());
        let (rest, k) = (0.5 + 0.4 * r.next(), 3.0);
        let g = bar_gradient(V3::<f64>::of(p), V3::of(q), rest, k);
        let f = f64x::axial_force(DVec3::from(p), DVec3::from(q), rest, k);
        assert!(close(-DVec3::from(g[0].value()), f, 1e-12));
        assert!(close(-DVec3::from(g[1].value()), -f, 1e-12));
        // Faces.
        let (a, b, c) = (r.point(), r.point(), r.point());
        let rest = [0.9 + 0.1 * r.next(), 1.0, 1.2];
        let g = face_gradient(V3::<f64>::of(a), V3::of(b), V3::of(c), rest, 0.7);
        let (_, f) = f64x::face_angle_forces(
            DVec3::from(a),
            DVec3::from(b),
            DVec3::from(c),
            rest,
            0.7,
            FACE_GUARD,
        );
        for k in 0..3 {
            assert!(
                close(-DVec3::from(g[k].value()), f[k], 1e-10),
                "face corner {k}"
            );
        }
        // Creases.
        let p = random_crease(&mut r);
        let (k, target) = (0.9, 1.3 * r.next());
        let (g, theta) = crease_gradient(p.map(V3::<f64>::of), k, target, 0.0).unwrap();
        let pd = p.map(DVec3::from);
        let n1 = f64x::face_normal(pd[2], pd[3], pd[0]);
        let n2 = f64x::face_normal(pd[3], pd[2], pd[1]);
        let mut th = 0.0;
        let f = f64x::crease_step(pd, n1, n2, k, target, &mut th, CREASE_GUARD).unwrap();
        assert!((th - theta).abs() < 1e-12);
        for a in 0..4 {
            assert!(
                close(-DVec3::from(g[a].value()), f[a], 1e-10),
                "crease node {a}"
            );
        }
    }
}

/// ‖H − H_fd‖ / ‖H‖ with H_fd from central differences of the analytic gradient.
fn fd_error<const M: usize>(
    x: [[f64; 3]; M],
    grad_f64: impl Fn([[f64; 3]; M]) -> Vec<f64>,
    h: &[f64],
) -> f64 {
    let n = 3 * M;
    let step = 1e-6;
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..n {
        let mut xp = x;
        let mut xm = x;
        xp[j / 3][j % 3] += step;
        xm[j / 3][j % 3] -= step;
        let (gp, gm) = (grad_f64(xp), grad_f64(xm));
        for i in 0..n {
            let fd = (gp[i] - gm[i]) / (2.0 * step);
            num += (fd - h[i * n + j]).powi(2);
            den += h[i * n + j].powi(2);
        }
    }
    (num / den).sqrt()
}

fn flat<const M: usize>(g: [V3<f64>; M]) -> Vec<f64> {
    g.iter().flat_map(|v| v.value()).collect()
}

/// ‖a − b‖ / ‖b‖ over all entries.
fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let n: f64 = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

#[test]
fn hessians_match_finite_differences_of_the_gradient() {
    // Central differences with a 1e-6 step are accurate to about 1e-9 relative on these
    // smooth, order-one configurations; the bound leaves four orders of margin.
    let mut r = Rng(0xfeed);
    for _ in 0..50 {
        let (p, q) = (r.point(), r.point());
        let h = hessian([p, q], |x| Some(bar_gradient(x[0], x[1], 0.7, 2.0))).unwrap();
        let e = fd_error(
            [p, q],
            |x| flat(bar_gradient(V3::of(x[0]), V3::of(x[1]), 0.7, 2.0)),
            &h,
        );
        assert!(e < 1e-5, "bar: {e}");

        let t = [r.point(), r.point(), r.point()];
        let rest = [1.0, 1.1, 1.04];
        let h = hessian(t, |x| Some(face_gradient(x[0], x[1], x[2], rest, 0.3))).unwrap();
        let e = fd_error(
            t,
            |x| {
                flat(face_gradient(
                    V3::of(x[0]),
                    V3::of(x[1]),
                    V3::of(x[2]),
                    rest,
                    0.3,
                ))
            },
            &h,
        );
        assert!(e < 1e-5, "face: {e}");
        // The closed form (what the solver assembles) against the dual numbers: the same
        // derivative by another route, so equal to rounding (1e-12 relative: a few hundred
        // operations on order-one values each lose at most a few ulps).
        let closed = face_hessian(t[0], t[1], t[2], rest, 0.3);
        let d = relative_difference(&closed, &h);
        assert!(d <= 1e-12, "face, closed form: {d}");

        let c = random_crease(&mut r);
        let h = hessian(c, |x| crease_gradient(x, 0.8, 0.4, 0.0).map(|g| g.0)).unwrap();
        // The closed form (what the solver assembles) against the dual numbers, as for
        // the face; with a target of 0.4 against random folds, θ − θ* is of order one, so
        // the second-derivative part is exercised.
        let closed = crease_hessian(c, 0.8, 0.4, 0.0).unwrap();
        let d = relative_difference(&closed, &h);
        assert!(d <= 1e-12, "crease, closed form: {d}");
        let e = fd_error(
            c,
            |x| flat(crease_gradient(x.map(V3::of), 0.8, 0.4, 0.0).unwrap().0),
            &h,
        );
        assert!(e < 1e-5, "crease: {e}");
    }
}

fn min_eigenvalue(h: &[f64], n: usize) -> (f64, f64) {
    let (l, _) = symmetric_eigen(h, n);
    let norm = l.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (l.iter().copied().fold(f64::MAX, f64::min), norm)
}

#[test]
fn projected_blocks_are_positive_semidefinite() {
    let mut r = Rng(0xbeef);
    let mut clamped = 0;
    for _ in 0..50 {
        let c = random_crease(&mut r);
        let mut h = hessian(c, |x| crease_gradient(x, 0.8, 2.0, 0.0).map(|g| g.0)).unwrap();
        clamped += project_psd(&mut h, 12);
        let (lo, norm) = min_eigenvalue(&h, 12);
        assert!(
            lo >= -1e-12 * norm,
            "projected crease block: {lo} of {norm}"
        );
        let gn = crease_gauss_newton(c, 0.8, 0.0).unwrap();
        let (lo, norm) = min_eigenvalue(&gn, 12);
        assert!(
            lo >= -1e-12 * norm,
            "Gauss–Newton crease block: {lo} of {norm}"
        );

        let t = [r.point(), r.point(), r.point()];
        let gn = face_gauss_newton(t[0], t[1], t[2], 0.3);
        let (lo, norm) = min_eigenvalue(&gn, 9);
        assert!(
            lo >= -1e-12 * norm,
            "Gauss–Newton face block: {lo} of {norm}"
        );

        // A compressed bar: the closed-form projection is the eigenvalue clamp.
        let (p, q) = (r.point(), r.point());
        let rest = 1.5 * (DVec3::from(q) - DVec3::from(p)).length();
        let mut exact = hessian([p, q], |x| Some(bar_gradient(x[0], x[1], rest, 2.0))).unwrap();
        assert!(
            project_psd(&mut exact, 6) > 0,
            "compression makes it indefinite"
        );
        let closed = bar_hessian_psd(p, q, rest, 2.0);
        let diff: f64 = exact
            .iter()
            .zip(&closed)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
        assert!(diff.sqrt() < 1e-9, "closed form vs clamp: {}", diff.sqrt());
    }
    assert!(
        clamped > 0,
        "the random creases far from target have negative curvature"
    );
}

#[test]
fn guarded_configurations_contribute_nothing() {
    // A wing on the crease line, and a crease of zero length.
    let on_line = [[0.5, 0.0, 0.0], [0.3, -0.5, 0.0], [0.0; 3], [1.0, 0.0, 0.0]];
    assert!(crease_gradient(on_line.map(V3::<f64>::of), 1.0, 1.0, 0.0).is_none());
    assert_eq!(crease_energy(on_line, 1.0, 1.0, 0.0), 0.0);
    assert!(crease_hessian(on_line, 1.0, 1.0, 0.0).is_none());
    let collapsed = [[0.5, 0.5, 0.0], [0.3, -0.5, 0.0], [0.0; 3], [0.0; 3]];
    assert!(crease_hessian(collapsed, 1.0, 1.0, 0.0).is_none());
    assert!(crease_gauss_newton(collapsed, 1.0, 0.0).is_none());
    // A degenerate triangle has no normal: no face force, finite everything.
    let g = face_gradient(
        V3::<f64>::of([0.0; 3]),
        V3::of([1.0, 0.0, 0.0]),
        V3::of([2.0, 0.0, 0.0]),
        [1.0; 3],
        1.0,
    );
    assert!(g.iter().all(|v| v.value() == [0.0; 3]));
    let h = face_hessian([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0; 3], 1.0);
    assert!(h.iter().all(|&v| v == 0.0));
    // A side under the face guard: its two corners drop out of the closed-form Hessian as
    // they do out of the gradient (and so of the dual-number Hessian).
    let short = FACE_GUARD * 0.5;
    let t = [[0.0; 3], [short, 0.0, 0.0], [0.3, 1.0, 0.2]];
    let rest = [1.2, 0.4, 0.9];
    let dual = hessian(t, |x| Some(face_gradient(x[0], x[1], x[2], rest, 1.0))).unwrap();
    let closed = face_hessian(t[0], t[1], t[2], rest, 1.0);
    let norm = dual.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(norm > 0.0, "the third corner still has a spring");
    for (a, b) in dual.iter().zip(&closed) {
        assert!((a - b).abs() <= 1e-9 * norm, "{a} against {b}");
    }
}

/// Two triangles sharing the crease (0,0)–(0,1): the left one, with vertex (−1, 0.5), fixed;
/// the right one's tip (d, 0.5) free. A flat crease (target 0) of stiffness `k_fold`.
fn cantilever(d: f64) -> (Model, usize) {
    let text = format!(
        r#"{{"vertices_coords": [[0,0],[0,1],[-1,0.5],[{d},0.5]],
        "edges_vertices": [[0,1],[1,2],[2,0],[0,3],[3,1]],
        "edges_assignment": ["V","B","B","B","B"], "edges_foldAngle": [0,null,null,null,null],
        "faces_vertices": [[0,1,2],[0,3,1]],
        "origami:vertices_fixed": [true,true,true,false]}}"#
    );
    let cp =
        fold_io::read_fold(&text, "cantilever.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "cantilever.fold").unwrap();
    (Model::new(&mesh, &ModelOptions::default()).unwrap(), 3)
}

fn stiff() -> Params {
    // Bars a million times the crease: the wing turns as a rigid body.
    Params::DEFAULT
        .with_axial_stiffness(1e6)
        .with_fold_stiffness(0.7)
        .with_face_stiffness(0.2)
}

#[test]
fn a_cantilever_turns_by_force_times_lever_arm_over_stiffness() {
    let (model, tip) = cantilever(1.0);
    let n = model.nodes();
    // Lever arm: the tip's distance from the crease line (model units).
    let p = model.rest[tip].as_dvec3();
    let d = p.x - model.rest[0].as_dvec3().x;
    let k = model.crease_rest[0] as f64 * 0.7;
    // A small force normal to the sheet: Δθ = F d / k of 0.01 rad.
    let force = 0.01 * k / d;
    let mut loads = Loads {
        force: vec![None; n],
        displacement: vec![],
    };
    loads.force[tip] = Some([0.0, 0.0, force]);
    let mut s = ImplicitSolver::new(model, stiff(), ImplicitOptions::DEFAULT)
        .unwrap()
        .with_loads(loads)
        .unwrap();
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    let theta = s.read_state().unwrap().theta[0] as f64;
    let want = force * d / k;
    // Small-load theory neglects the O(Δθ²) change of the lever arm (1e-4 relative here)
    // and the bars' stretch (1e-6): 1 % is ample.
    assert!(
        (theta.abs() - want).abs() <= 0.01 * want,
        "Δθ {theta} against F d / k = {want}"
    );
    // The supports balance the load.
    let c = r.curve.last().unwrap();
    assert_eq!(c.load_factor, 1.0);
    assert!(
        (c.reaction[2] + force).abs() <= 1e-6 * force,
        "{:?}",
        c.reaction
    );
    assert!((c.displacement - d * want).abs() <= 0.01 * d * want);
}

#[test]
fn a_prescribed_displacement_gives_the_reaction_the_hinge_predicts() {
    let (model, tip) = cantilever(1.0);
    let n = model.nodes();
    let d = model.rest[tip].as_dvec3().x - model.rest[0].as_dvec3().x;
    let k = model.crease_rest[0] as f64 * 0.7;
    // Move the tip along its arc about the crease by θ = 0.01 rad: the hinge alone resists,
    // with a force k θ / d on the tip, tangent to the arc.
    let theta = 0.01f64;
    let mut loads = Loads {
        force: vec![],
        displacement: vec![None; n],
    };
    loads.displacement[tip] = Some([d * (theta.cos() - 1.0), 0.0, d * theta.sin()]);
    let mut s = ImplicitSolver::new(model, stiff(), ImplicitOptions::DEFAULT.with_load_steps(4))
        .unwrap()
        .with_loads(loads)
        .unwrap();
    let r = s.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    assert_eq!(r.curve.len(), 4, "one point per load step");
    assert!(r
        .curve
        .windows(2)
        .all(|w| w[0].load_factor < w[1].load_factor));
    let c = r.curve.last().unwrap();
    let want = k * theta / d;
    // The reaction over every held node (the fixed triangle and the lifted tip) sums to zero;
    // the tip alone carries the force the hinge predicts.
    assert!(
        c.reaction.iter().all(|x| x.abs() < 1e-6 * want),
        "{:?}",
        c.reaction
    );
    // Along the arc's tangent only the hinge resists: the tip's bars are orthogonal to it (and
    // carry the tension of the f32 rounding of the model's rest state, ~1e-8 of their length
    // times a stiffness of 2e6, which the prescribed motion cannot relax).
    let tip_force = DVec3::from(s.support_force(tip));
    let tangent = DVec3::new(-theta.sin(), 0.0, theta.cos());
    let along = tip_force.dot(tangent).abs();
    assert!(
        (along - want).abs() <= 0.01 * want,
        "tip reaction {tip_force:?}: {along} along the arc against k θ / d = {want}"
    );
}

#[test]
fn newton_converges_quadratically_near_a_solution() {
    // The cantilever driven to 30°, then 31.5°, at stiff settings: a rigid rotation, zero
    // residual at the solution, where Gauss–Newton is Newton.
    let text = r#"{"vertices_coords": [[0,0],[0,1],[-1,0.5],[1,0.5]],
        "edges_vertices": [[0,1],[1,2],[2,0],[0,3],[3,1]],
        "edges_assignment": ["V","B","B","B","B"], "edges_foldAngle": [30,null,null,null,null],
        "faces_vertices": [[0,1,2],[0,3,1]],
        "origami:vertices_fixed": [true,true,true,false]}"#;
    let cp = fold_io::read_fold(text, "hinge.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "hinge.fold").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let o = ImplicitOptions {
        first_increment: 100.0,
        tolerance: 1e-14,
        ..ImplicitOptions::DEFAULT
    };
    // Origami Simulator's axial stiffness (EA 20), so that the hinge is not a thousand-fold
    // stiffness contrast: the quadratic constant stays of order one.
    let p = Params::DEFAULT.with_face_stiffness(0.0);
    let mut s = ImplicitSolver::new(model, p, o).unwrap();
    assert!(s.solve().unwrap().converged);
    // Near that solution: 1.5° more (a 105 % fold of 30°), reached from 30°.
    s.set_params(p.with_fold_percent(105.0)).unwrap();
    let r = s.solve().unwrap().clone();
    let h = &r.residual_history;
    assert!(r.converged && h.len() >= 3, "{r:?}");
    // Quadratic: each residual below a constant times the square of the one before once they
    // are small (r_{k+1} ≤ 10 r_k²; measured constants here are under 1), checked over every
    // ratio whose residuals are under 1e-2 and above rounding.
    let tail: Vec<(f64, f64)> = h
        .windows(2)
        .map(|w| (w[0], w[1]))
        .filter(|(a, b)| *a < 1e-2 && *b > 1e-15)
        .collect();
    assert!(!tail.is_empty(), "{h:?}");
    for (a, b) in tail {
        assert!(
            b <= 10.0 * a * a,
            "{b:e} after {a:e}: not quadratic ({h:?})"
        );
    }
}

#[test]
fn a_singular_system_still_gives_a_finite_state_and_says_so() {
    // A square of two triangles whose only crease is unassigned: a free hinge, no fixed
    // vertex: six rigid-body modes and a mechanism, nothing to hold them.
    let text = r#"{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]],
        "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
        "edges_assignment": ["B","B","B","B","U"]}"#;
    let cp = fold_io::read_fold(text, "free.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "free.fold").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let start = model.rest.clone();
    let mut s = ImplicitSolver::new(model, Params::DEFAULT, ImplicitOptions::DEFAULT).unwrap();
    let r = s.solve().unwrap().clone();
    let st = s.read_state().unwrap();
    assert!(st.pos.iter().all(|p| p.is_finite()));
    assert!(r.converged, "{r:?}");
    assert!(
        r.notes.iter().any(|n| n.contains("rigid-body"))
            && r.notes.iter().any(|n| n.contains("freely")),
        "{:?}",
        r.notes
    );
    // Nothing drives it: it stays where it was.
    for (a, b) in st.pos.iter().zip(&start) {
        assert!((*a - *b).length() < 1e-6);
    }
}

#[test]
fn a_load_on_a_mechanism_is_reported() {
    // The cantilever with a free hinge (no stiffness): a force at the tip cannot be carried.
    let text = r#"{"vertices_coords": [[0,0],[0,1],[-1,0.5],[1,0.5]],
        "edges_vertices": [[0,1],[1,2],[2,0],[0,3],[3,1]],
        "edges_assignment": ["U","B","B","B","B"],
        "faces_vertices": [[0,1,2],[0,3,1]],
        "origami:vertices_fixed": [true,true,true,false],
        "origami:vertices_force": [null,null,null,[0,0,0.01]]}"#;
    let cp = fold_io::read_fold(text, "flap.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "flap.fold").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let loads = Loads::of_mesh(&mesh, &model);
    let mut s = ImplicitSolver::new(
        model,
        Params::DEFAULT.with_face_stiffness(0.0),
        ImplicitOptions::DEFAULT,
    )
    .unwrap()
    .with_loads(loads)
    .unwrap();
    // Reported either way: as a divergence (the flap flew off) or as a warning (it found
    // where the mechanism ends, standing up along the force).
    match s.solve() {
        Err(e) => assert!(e.to_string().contains("mechanism"), "{e}"),
        Ok(r) => assert!(
            r.warnings.iter().any(|w| w.contains("mechanism")),
            "{:?}",
            r.warnings
        ),
    }
}

#[test]
fn with_a_time_step_the_path_ends_at_the_same_equilibrium() {
    // Backward Euler's incremental potential changes the path, not where it ends.
    let text = r#"{"vertices_coords": [[0,0],[0,1],[-1,0.5],[1,0.5]],
        "edges_vertices": [[0,1],[1,2],[2,0],[0,3],[3,1]],
        "edges_assignment": ["V","B","B","B","B"], "edges_foldAngle": [60,null,null,null,null],
        "faces_vertices": [[0,1,2],[0,3,1]],
        "origami:vertices_fixed": [true,true,true,false]}"#;
    let cp = fold_io::read_fold(text, "hinge.fold", &fold_io::FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "hinge.fold").unwrap();
    let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
    let mut statics =
        ImplicitSolver::new(model.clone(), Params::DEFAULT, ImplicitOptions::DEFAULT).unwrap();
    assert!(statics.solve().unwrap().converged);
    let o = ImplicitOptions::DEFAULT.with_time_step(Some(0.5));
    let mut dynamic = ImplicitSolver::new(model, Params::DEFAULT, o).unwrap();
    let r = dynamic.solve().unwrap().clone();
    assert!(r.converged, "{r:?}");
    // It settled (more increments than the static path's: the time steps at the end).
    assert!(r.increments > statics.report().increments);
    let (a, b) = (
        statics.read_state().unwrap().theta[0],
        dynamic.read_state().unwrap().theta[0],
    );
    // Both at rest at 60° to the settling tolerance (a step moving nodes under 1e-9).
    assert!(
        (a - b).abs() < 1e-5 && (a.to_degrees() - 60.0).abs() < 0.01,
        "{a} {b}"
    );
}
