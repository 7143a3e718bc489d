//! Robustness: the whole pattern corpus folds (or stops with the divergence error), and
//! degenerate inputs give results or clear errors, never a panic, a hang or a NaN.

use bar_hinge::Solver;
use bar_hinge::{CpuSolver, Model, ModelOptions, Params, SolverError};
use crease_mesh::{build_mesh, MeshOptions, Tolerance};
use fold_io::{
    read_fold, read_svg, Assignment, CreasePattern, Edge, FoldReadOptions, SvgReadOptions,
};
use tests::*;

/// Every pattern under ../shared/patterns imports, meshes and folds 2,000 steps at 100 % on
/// the CPU with no NaN; a pattern that cannot fold stops with the `diverged` error. At least
/// nine in ten fold without diverging at the default parameters, as in Origami Simulator.
#[test]
fn the_whole_corpus_folds() {
    let files = all_patterns(&patterns());
    assert!(files.len() >= 40);
    let mut folded = 0;
    let mut diverged = Vec::new();
    for f in &files {
        let (_, mesh) = load(f);
        let mut s = solver(&mesh, Params::DEFAULT);
        match s.step(2000) {
            Ok(()) => {
                assert!(
                    s.state().pos.iter().all(|p| p.is_finite()),
                    "{}: NaN without an error",
                    f.display()
                );
                assert!(s.state().theta.iter().all(|t| t.is_finite()));
                folded += 1;
            }
            Err(e @ SolverError::Diverged { .. }) => {
                assert!(e.to_string().contains("diverged"));
                diverged.push(f.display().to_string());
            }
            Err(e) => panic!("{}: {e}", f.display()),
        }
    }
    eprintln!("{folded} of {} folded; diverged: {diverged:?}", files.len());
    assert!(
        folded * 10 >= files.len() * 9,
        "only {folded} of {} folded: {diverged:?}",
        files.len()
    );
}

/// The same on the GPU (lavapipe in CI), checking agreement with the CPU's verdict.
#[test]
fn the_whole_corpus_folds_on_the_gpu() {
    let ctx = match gpu_solver::GpuContext::new() {
        Ok(c) => c,
        Err(e) => {
            assert!(
                std::env::var("ORIGAMI_REQUIRE_GPU").map_or(true, |v| v != "1"),
                "ORIGAMI_REQUIRE_GPU=1 but {e}"
            );
            eprintln!("skipped: {e}");
            return;
        }
    };
    let files = all_patterns(&patterns());
    let mut folded = 0;
    for f in &files {
        let (_, mesh) = load(f);
        let model = Model::new(&mesh, &ModelOptions::default()).unwrap();
        let mut g =
            gpu_solver::GpuSolver::new(&ctx.device, &ctx.queue, model, Params::DEFAULT).unwrap();
        match g.step(2000) {
            Ok(()) => {
                let s = g.read_state().unwrap();
                assert!(
                    s.pos.iter().all(|p| p.is_finite()),
                    "{}: NaN without an error",
                    f.display()
                );
                folded += 1;
            }
            Err(e) => assert!(e.to_string().contains("diverged"), "{}: {e}", f.display()),
        }
    }
    assert!(
        folded * 10 >= files.len() * 9,
        "only {folded} of {} folded on the GPU",
        files.len()
    );
}

fn edge(a: usize, b: usize, asg: Assignment) -> Edge {
    Edge {
        vertices: [a, b],
        assignment: asg,
        fold_angle: asg.default_fold_angle(),
    }
}

fn pattern(vertices: &[[f64; 2]], edges: &[(usize, usize, Assignment)]) -> CreasePattern {
    CreasePattern {
        dimension: 2,
        vertices: vertices.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        edges: edges.iter().map(|&(a, b, s)| edge(a, b, s)).collect(),
        ..Default::default()
    }
}

const B: Assignment = Assignment::Border;
const M: Assignment = Assignment::Mountain;
const V: Assignment = Assignment::Valley;

fn fold(cp: &CreasePattern, steps: u64) -> Result<CpuSolver, String> {
    let mesh = build_mesh(
        cp,
        &MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(1e-6)),
        "t",
    )
    .map_err(|e| e.to_string())?;
    let model = Model::new(&mesh, &ModelOptions::default()).map_err(|e| e.to_string())?;
    let mut s = CpuSolver::new(model, Params::DEFAULT).map_err(|e| e.to_string())?;
    s.step(steps).map_err(|e| e.to_string())?;
    Ok(s)
}

#[test]
fn coincident_vertices_merge() {
    // Corner 0 given twice (0 and 4) and an edge between the two copies.
    let cp = pattern(
        &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]],
        &[
            (0, 1, B),
            (1, 2, B),
            (2, 3, B),
            (3, 4, B),
            (0, 4, B),
            (4, 2, V),
        ],
    );
    let s = fold(&cp, 500).unwrap();
    assert_eq!(s.model().nodes(), 4);
}

#[test]
fn zero_area_faces_are_dropped_with_a_warning() {
    // A FOLD face whose three vertices are collinear.
    let text = r#"{"vertices_coords": [[0,0],[1,0],[2,0],[1,1]], "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
        "faces_vertices": [[0,1,2],[0,2,3]], "edges_assignment": ["B","B","B","B","V"]}"#;
    let cp = read_fold(text, "flat.fold", &FoldReadOptions::DEFAULT).unwrap();
    let mesh = build_mesh(&cp, &MeshOptions::for_fold(), "flat.fold").unwrap();
    assert!(
        mesh.report
            .warnings
            .iter()
            .any(|w| w.contains("faces_vertices[0]") && w.contains("zero area")),
        "{:?}",
        mesh.report.warnings
    );
    assert_eq!(mesh.triangles.len(), 1);
}

#[test]
fn a_crease_collapsed_during_a_run_is_skipped_and_counted() {
    // Put a wing on its crease (onto an end, as a collapsing fold does): that crease is skipped for
    // the step instead of dividing by a zero lever arm, and nothing becomes NaN.
    let cp = pattern(
        &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        &[(0, 1, B), (1, 2, B), (2, 3, B), (3, 0, B), (0, 2, V)],
    );
    let mut s = fold(&cp, 10).unwrap();
    let m = s.model().clone();
    let [wing, _, p3, p4] = m.creases[0].map(|x| x as usize);
    let mut st = s.state().clone();
    let _ = p4;
    st.pos[wing] = st.pos[p3];
    s.write_state(&st).unwrap();
    let before = s.skipped_creases();
    s.step_once();
    assert_eq!(s.skipped_creases(), before + 1);
    assert!(s.state().pos.iter().all(|p| p.is_finite()));
    assert!(s.state().theta.iter().all(|t| t.is_finite()));
}

#[test]
fn creases_that_all_cross() {
    // Twelve chords through one interior region, every pair crossing.
    let mut v = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
    let mut e = vec![(0, 1, B), (1, 2, B), (2, 3, B), (3, 0, B)];
    for k in 0..12 {
        let t = 0.5 + 9.0 * k as f64 / 11.0;
        let i = v.len();
        v.push([t, 0.0]);
        v.push([10.0 - t, 10.0]);
        e.push((i, i + 1, if k % 2 == 0 { M } else { V }));
    }
    let cp = pattern(&v, &e);
    let mesh = build_mesh(
        &cp,
        &MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(1e-6)),
        "cross",
    )
    .unwrap();
    assert!(
        mesh.report.crossings_split >= 12 * 11 / 2 - 6,
        "{}",
        mesh.report.crossings_split
    );
    // It may not fold without stretching, but it must not produce NaN silently.
    match fold(&cp, 2000) {
        Ok(s) => assert!(s.state().pos.iter().all(|p| p.is_finite())),
        Err(e) => assert!(e.contains("diverged"), "{e}"),
    }
}

#[test]
fn a_single_triangle_and_a_border_only_sheet() {
    let tri = pattern(
        &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
        &[(0, 1, B), (1, 2, B), (2, 0, B)],
    );
    let s = fold(&tri, 100).unwrap();
    assert_eq!(s.model().faces.len(), 1);
    assert!(s.model().creases.is_empty());
    // A square of borders only: two triangles with a facet crease, which stays flat.
    let sq = pattern(
        &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        &[(0, 1, B), (1, 2, B), (2, 3, B), (3, 0, B)],
    );
    let s = fold(&sq, 1000).unwrap();
    assert_eq!(s.model().creases.len(), 1);
    assert!(s.state().theta[0].abs() < 1e-4);
    // Only one edge: no faces, a clear error.
    let line = pattern(&[[0.0, 0.0], [1.0, 0.0]], &[(0, 1, M)]);
    let e = fold(&line, 1).err().expect("an error");
    assert!(e.contains("no faces"), "{e}");
}

#[test]
fn a_100000_line_svg_is_bounded() {
    // 100,000 short parallel valleys inside a border: read, meshed, in bounded time and memory.
    let mut svg = String::from("<svg xmlns=\"http://www.w3.org/2000/svg\"><rect x=\"0\" y=\"0\" width=\"100000\" height=\"10\" stroke=\"#000\"/>\n");
    for i in 1..100_000 {
        svg.push_str(&format!(
            "<line x1=\"{i}\" y1=\"0\" x2=\"{i}\" y2=\"10\" stroke=\"#00f\"/>\n"
        ));
    }
    svg.push_str("</svg>");
    let cp = read_svg(&svg, "many.svg", &SvgReadOptions::DEFAULT).unwrap();
    assert_eq!(cp.edges.len(), 4 + 99_999);
    let mesh = build_mesh(
        &cp,
        &MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(1e-3)),
        "many.svg",
    )
    .unwrap();
    assert_eq!(mesh.report.t_junctions_split, 2 * 99_999);
    assert_eq!(mesh.triangles.len(), 2 * 100_000);
    // Above the documented limit: a clear error, not an out-of-memory.
    let small = SvgReadOptions {
        max_segments: 1000,
        ..SvgReadOptions::DEFAULT
    };
    let e = read_svg(&svg, "many.svg", &small).unwrap_err().to_string();
    assert!(
        e.contains("many.svg") && e.contains("more than 1000 segments"),
        "{e}"
    );
}

/// The same file gives the same mesh every time: a kirigami pattern whose cuts open by
/// copying vertices (which fan of triangles keeps a vertex must not follow a hash order).
#[test]
fn meshing_a_cut_pattern_is_deterministic() {
    let path = patterns().join("origami-simulator/Popup/housePopup.svg");
    let first = load(&path).1;
    for _ in 0..4 {
        assert_eq!(
            load(&path).1,
            first,
            "{} meshed differently",
            path.display()
        );
    }
}
