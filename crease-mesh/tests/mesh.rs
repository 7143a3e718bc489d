//! crease-mesh on hand-made and shared patterns, with invariants that any valid mesh keeps.

use crease_mesh::*;
use fold_io::{read_file, read_svg, Assignment, CreasePattern, Edge, ReadOptions, SvgReadOptions};
use proptest::prelude::*;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

fn patterns() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns");
    assert!(p.is_dir(), "the shared patterns must be at {}", p.display());
    p
}

fn options_for(path: &Path) -> MeshOptions {
    if path.extension().is_some_and(|e| e == "svg") {
        MeshOptions::for_svg()
    } else {
        MeshOptions::for_fold()
    }
}

fn mesh_file(rel: &str) -> Mesh {
    let p = patterns().join(rel);
    let cp = read_file(&p, &ReadOptions::default()).unwrap();
    build_mesh(&cp, &options_for(&p), rel).unwrap()
}

fn tri_area(m: &Mesh, t: [usize; 3]) -> f64 {
    let [a, b, c] = t.map(|i| m.flat[i]);
    ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) / 2.0
}

/// Checks that hold for every valid mesh of a planar pattern:
/// * every triangle has positive area (counter-clockwise, non-degenerate);
/// * each edge's left triangle runs it forward, its right one backward;
/// * the triangles' total area equals the area enclosed by the boundary edges (Green's
///   theorem over border edges oriented with the paper on their left), so no triangle
///   overlaps another or leaves a gap;
/// * Euler: V − E + F = 2C − B per surface of genus 0 (C components, B boundary loops).
fn check_planar_invariants(m: &Mesh, name: &str) {
    let mut area = 0.0;
    for (i, &t) in m.triangles.iter().enumerate() {
        let a = tri_area(m, t);
        assert!(a > 0.0, "{name}: triangle {i} has area {a}");
        area += a;
    }
    let mut boundary = 0.0;
    let mut border_next: HashMap<usize, Vec<usize>> = HashMap::new();
    for (i, e) in m.edges.iter().enumerate() {
        let t = m.triangles[e.left];
        let [a, b] = e.vertices;
        let fwd = (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b);
        assert!(
            fwd,
            "{name}: edge {i} does not run forward in its left triangle"
        );
        if let Some(r) = e.right {
            let t = m.triangles[r];
            let back = (0..3).any(|k| t[k] == b && t[(k + 1) % 3] == a);
            assert!(
                back,
                "{name}: edge {i} does not run backward in its right triangle"
            );
        } else {
            let (p, q) = (m.flat[a], m.flat[b]);
            boundary += (p[0] * q[1] - q[0] * p[1]) / 2.0;
            border_next.entry(a).or_default().push(i);
        }
    }
    let scale = area.abs().max(1e-300);
    assert!(
        (area - boundary).abs() <= 1e-9 * scale,
        "{name}: triangles cover {area}, boundary encloses {boundary}"
    );

    // Components of triangles.
    let mut parent: Vec<usize> = (0..m.vertices.len()).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (root(&mut parent, t[k]), root(&mut parent, t[(k + 1) % 3]));
            parent[a] = b;
        }
    }
    let used: HashSet<usize> = m.triangles.iter().flatten().copied().collect();
    let comps: HashSet<usize> = used.iter().map(|&v| root(&mut parent, v)).collect();
    // Boundary loops: follow border edges head to tail; where a vertex starts several border
    // edges (a pinch), each outgoing edge is taken once.
    let mut visited = vec![false; m.edges.len()];
    let mut loops = 0;
    for (i, e) in m.edges.iter().enumerate() {
        if e.right.is_some() || visited[i] {
            continue;
        }
        loops += 1;
        let mut cur = i;
        while !visited[cur] {
            visited[cur] = true;
            let head = m.edges[cur].vertices[1];
            match border_next
                .get(&head)
                .and_then(|l| l.iter().find(|&&j| !visited[j]))
            {
                Some(&j) => cur = j,
                None => break,
            }
        }
    }
    let chi = used.len() as i64 - m.edges.len() as i64 + m.triangles.len() as i64;
    assert_eq!(
        chi,
        2 * comps.len() as i64 - loops,
        "{name}: Euler characteristic"
    );
}

fn square_with(lines: &[([f64; 2], [f64; 2], Assignment)]) -> CreasePattern {
    let mut cp = CreasePattern {
        dimension: 2,
        ..Default::default()
    };
    let add = |p: [f64; 2], q: [f64; 2], a: Assignment, cp: &mut CreasePattern| {
        let i = cp.vertices.len();
        cp.vertices.push([p[0], p[1], 0.0]);
        cp.vertices.push([q[0], q[1], 0.0]);
        cp.edges.push(Edge {
            vertices: [i, i + 1],
            assignment: a,
            fold_angle: a.default_fold_angle(),
        });
    };
    let c = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
    for k in 0..4 {
        add(c[k], c[(k + 1) % 4], Assignment::Border, &mut cp);
    }
    for &(p, q, a) in lines {
        add(p, q, a, &mut cp);
    }
    cp
}

fn opts() -> MeshOptions {
    MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(1e-6))
}

#[test]
fn square_with_one_diagonal() {
    let cp = square_with(&[([0.0, 0.0], [10.0, 10.0], Assignment::Valley)]);
    let m = build_mesh(&cp, &opts(), "t").unwrap();
    assert_eq!(m.triangles.len(), 2);
    assert_eq!(m.vertices.len(), 4);
    assert_eq!(m.report.vertices_merged, 6);
    let creases: Vec<_> = m.edges.iter().filter(|e| e.right.is_some()).collect();
    assert_eq!(creases.len(), 1);
    assert_eq!(creases[0].assignment, Assignment::Valley);
    assert_eq!(
        m.edges
            .iter()
            .filter(|e| e.assignment == Assignment::Border)
            .count(),
        4
    );
    assert_eq!(m.report.facet_creases_added, 0);
    check_planar_invariants(&m, "diagonal");
}

#[test]
fn crossings_and_t_junctions_split() {
    let cp = square_with(&[
        ([0.0, 0.0], [10.0, 10.0], Assignment::Valley),
        ([10.0, 0.0], [0.0, 10.0], Assignment::Valley),
        ([5.0, 0.0], [5.0, 5.0], Assignment::Mountain),
    ]);
    let m = build_mesh(&cp, &opts(), "t").unwrap();
    // The diagonals cross once; the mountain line ends on their crossing and starts on the
    // bottom border's interior (a T-junction).
    assert_eq!(m.report.crossings_split, 1);
    assert!(m.report.t_junctions_split >= 1);
    assert_eq!(m.vertices.len(), 6);
    assert_eq!(m.triangles.len(), 5);
    assert_eq!(m.report.facet_creases_added, 0);
    // The input valley 4 (first diagonal) is now two mesh edges.
    assert_eq!(m.edge_map[4].len(), 2);
    check_planar_invariants(&m, "cross");
}

#[test]
fn hexagon_and_holes_triangulate_with_facet_creases() {
    // A regular hexagon: 4 triangles, 3 facet creases.
    let mut cp = CreasePattern {
        dimension: 2,
        ..Default::default()
    };
    for k in 0..6 {
        let a = std::f64::consts::PI / 3.0 * k as f64;
        cp.vertices.push([a.cos(), a.sin(), 0.0]);
        cp.edges.push(Edge {
            vertices: [k, (k + 1) % 6],
            assignment: Assignment::Border,
            fold_angle: None,
        });
    }
    let m = build_mesh(&cp, &MeshOptions::DEFAULT, "hex").unwrap();
    assert_eq!(m.triangles.len(), 4);
    assert_eq!(m.report.facet_creases_added, 3);
    assert!(m
        .edges
        .iter()
        .filter(|e| e.origin == EdgeOrigin::Added)
        .all(|e| e.assignment == Assignment::Flat && e.target == Some(0.0)));
    check_planar_invariants(&m, "hex");

    // A square with a square hole floating inside (Origami Simulator cannot do this).
    let mut cp = square_with(&[]);
    let h = [[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]];
    for k in 0..4 {
        let i = cp.vertices.len();
        cp.vertices.push([h[k][0], h[k][1], 0.0]);
        cp.vertices
            .push([h[(k + 1) % 4][0], h[(k + 1) % 4][1], 0.0]);
        cp.edges.push(Edge {
            vertices: [i, i + 1],
            assignment: Assignment::Border,
            fold_angle: None,
        });
    }
    let m = build_mesh(&cp, &opts(), "hole").unwrap();
    assert_eq!(m.report.holes, 1);
    let area: f64 = m.triangles.iter().map(|&t| tri_area(&m, t)).sum();
    assert!((area - 96.0).abs() < 1e-9, "{area}");
    check_planar_invariants(&m, "hole");
}

#[test]
fn a_slit_opens_and_a_full_cut_separates() {
    // A cut from the left border to the middle: the border end splits, the inner end stays.
    let cp = square_with(&[
        ([0.0, 5.0], [5.0, 5.0], Assignment::Cut),
        ([5.0, 5.0], [10.0, 5.0], Assignment::Valley),
    ]);
    let m = build_mesh(&cp, &opts(), "slit").unwrap();
    assert_eq!(m.report.cut_vertices_duplicated, 1);
    let cut_sides: Vec<_> = m
        .edges
        .iter()
        .filter(|e| e.origin == EdgeOrigin::Input(4))
        .collect();
    assert_eq!(cut_sides.len(), 2, "the cut is two edges");
    assert!(cut_sides
        .iter()
        .all(|e| e.assignment == Assignment::Border && e.right.is_none()));
    // They share the inner end (5, 5) and not the border end.
    let inner = |e: &&MeshEdge| {
        e.vertices
            .iter()
            .copied()
            .find(|&v| m.flat[v] == [5.0, 5.0])
    };
    assert_eq!(inner(&cut_sides[0]), inner(&cut_sides[1]));
    assert!(inner(&cut_sides[0]).is_some());
    check_planar_invariants(&m, "slit");

    let cp = square_with(&[([0.0, 5.0], [10.0, 5.0], Assignment::Cut)]);
    let m = build_mesh(&cp, &opts(), "cut").unwrap();
    assert_eq!(m.report.cut_vertices_duplicated, 2);
    // No hinge joins the two halves: every crease has both triangles on one side of y = 5.
    let side = |t: usize| m.triangles[t].iter().map(|&v| m.flat[v][1]).sum::<f64>() > 15.0;
    for e in m.edges.iter().filter(|e| e.right.is_some()) {
        assert_eq!(
            side(e.left),
            side(e.right.unwrap()),
            "a hinge crosses the cut"
        );
    }
    check_planar_invariants(&m, "cut");
}

#[test]
fn the_app_s_cut_opening_drops_a_corner_left_straight_between_two_border_edges() {
    // A cut from the left border along y = 5 through (5, 5) to (7, 5), a valley on to the
    // right border, a mountain down from (5, 5). Above the cut, (5, 5)'s copy has only the
    // two halves of the cut: straight, both border edges once opened, so the app removes it
    // and the face above has one border edge from (0, 5) to (7, 5). Below, (5, 5) stays.
    let cp = square_with(&[
        ([0.0, 5.0], [5.0, 5.0], Assignment::Cut),
        ([5.0, 5.0], [7.0, 5.0], Assignment::Cut),
        ([7.0, 5.0], [10.0, 5.0], Assignment::Valley),
        ([5.0, 5.0], [5.0, 0.0], Assignment::Mountain),
    ]);
    let at = |m: &Mesh, p: [f64; 2]| (0..m.flat.len()).filter(|&v| m.flat[v] == p).count();
    let border_between = |m: &Mesh, p: [f64; 2], q: [f64; 2]| {
        m.edges
            .iter()
            .filter(|e| {
                let (a, b) = (m.flat[e.vertices[0]], m.flat[e.vertices[1]]);
                e.assignment == Assignment::Border && ((a, b) == (p, q) || (a, b) == (q, p))
            })
            .count()
    };
    let app = build_mesh(&cp, &opts().with_triangulation(Triangulation::App), "app").unwrap();
    assert_eq!(at(&app, [5.0, 5.0]), 1, "one (5, 5): the lower side's");
    assert_eq!(border_between(&app, [0.0, 5.0], [7.0, 5.0]), 1);
    assert_eq!(border_between(&app, [0.0, 5.0], [5.0, 5.0]), 1);
    assert_eq!(border_between(&app, [5.0, 5.0], [7.0, 5.0]), 1);
    assert_eq!(app.report.edges_off_paper, 0, "{:?}", app.report.warnings);
    assert!(app.report.min_triangle_angle_deg > 1.0);
    check_planar_invariants(&app, "app cut");
    // The default keeps both copies of (5, 5) and both sides of the cut as they are.
    let default = build_mesh(&cp, &opts(), "default").unwrap();
    assert_eq!(at(&default, [5.0, 5.0]), 2);
    assert_eq!(border_between(&default, [0.0, 5.0], [7.0, 5.0]), 0);
    assert_eq!(border_between(&default, [0.0, 5.0], [5.0, 5.0]), 2);
    check_planar_invariants(&default, "default cut");
}

#[test]
fn a_crease_along_a_split_border_piece_keeps_one_edge_the_crease() {
    // A mountain from (0, 4) to (0.5, 6), 0.5 from the left border, and a valley from
    // (0.5, 6) into the sheet: with a merge tolerance of 1, the border splits at (0.5, 6)
    // (a T-junction), and its piece from there to (0, 4) runs where the mountain does.
    let cp = square_with(&[
        ([0.0, 4.0], [0.5, 6.0], Assignment::Mountain),
        ([0.5, 6.0], [5.0, 6.0], Assignment::Valley),
        ([0.0, 4.0], [5.0, 4.0], Assignment::Valley),
    ]);
    for t in [Triangulation::Delaunay, Triangulation::App] {
        let options = MeshOptions::DEFAULT
            .with_merge_tolerance(Tolerance::Absolute(1.0))
            .with_triangulation(t);
        let m = build_mesh(&cp, &options, "border").unwrap();
        assert_eq!(
            m.report.edges_off_paper, 0,
            "{t:?}: {:?}",
            m.report.warnings
        );
        assert_eq!(m.report.duplicate_edges_dropped, 1, "{t:?}");
        let mountains: Vec<&MeshEdge> = m
            .edges
            .iter()
            .filter(|e| e.assignment == Assignment::Mountain)
            .collect();
        assert_eq!(mountains.len(), 1, "{t:?}");
        // It bounds the sheet: one triangle.
        assert!(mountains[0].right.is_none(), "{t:?}");
        check_planar_invariants(&m, &format!("{t:?}"));
    }
}

#[test]
fn merge_tolerance_and_input_order() {
    // A FOLD-like pattern that needs no change keeps every index.
    let cp = square_with(&[([0.0, 0.0], [10.0, 10.0], Assignment::Mountain)]);
    let mut compact = CreasePattern {
        dimension: 2,
        ..Default::default()
    };
    compact.vertices = vec![
        [0.0, 0.0, 0.0],
        [10.0, 0.0, 0.0],
        [10.0, 10.0, 0.0],
        [0.0, 10.0, 0.0],
    ];
    compact.edges = (0..4)
        .map(|k| Edge {
            vertices: [k, (k + 1) % 4],
            assignment: Assignment::Border,
            fold_angle: None,
        })
        .chain([Edge {
            vertices: [0, 2],
            assignment: Assignment::Mountain,
            fold_angle: Some(-180.0),
        }])
        .collect();
    let m = build_mesh(&compact, &MeshOptions::DEFAULT, "c").unwrap();
    assert_eq!(
        m.vertices.iter().map(|p| [p[0], p[1]]).collect::<Vec<_>>(),
        compact
            .vertices
            .iter()
            .map(|p| [p[0], p[1]])
            .collect::<Vec<_>>()
    );
    assert_eq!(m.vertex_map, vec![Some(0), Some(1), Some(2), Some(3)]);
    for (i, e) in m.edges.iter().take(5).enumerate() {
        assert_eq!(e.origin, EdgeOrigin::Input(i));
    }
    // Shift a corner by 0.5: merged at tolerance 1, not at 0.1.
    let mut moved = cp.clone();
    moved.vertices[9] = [10.5, 10.0, 0.0];
    let m = build_mesh(
        &moved,
        &MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(1.0)),
        "m",
    )
    .unwrap();
    assert_eq!(m.vertices.len(), 4);
    assert!(build_mesh(
        &moved,
        &MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(0.1)),
        "m"
    )
    .unwrap()
    .report
    .warnings
    .iter()
    .any(|w| w.contains("lie on no face") || w.contains("dangling")));
}

#[test]
fn collinear_merge_is_optional() {
    let cp = square_with(&[
        ([0.0, 5.0], [5.0, 5.0], Assignment::Valley),
        ([5.0, 5.0], [10.0, 5.0], Assignment::Valley),
    ]);
    let plain = build_mesh(&cp, &opts(), "c").unwrap();
    let merged = build_mesh(&cp, &opts().with_merge_collinear(true), "c").unwrap();
    assert_eq!(plain.report.collinear_vertices_merged, 0);
    assert!(merged.report.collinear_vertices_merged >= 1);
    assert!(merged.vertices.len() < plain.vertices.len());
    check_planar_invariants(&merged, "collinear");
}

#[test]
fn known_shared_counts() {
    let m = mesh_file("origami-simulator/SimpleFolds/simpleVertex.svg");
    // Origami Simulator's mesh of this file has 9 nodes and 8 triangles (four squares).
    assert_eq!(m.vertices.len(), 9);
    assert_eq!(m.triangles.len(), 8);
    assert_eq!(m.report.facet_creases_added, 4);

    let m = mesh_file("origami-simulator/Bases/birdBase.svg");
    let n_mv = m
        .edges
        .iter()
        .filter(|e| matches!(e.assignment, Assignment::Mountain | Assignment::Valley))
        .count();
    assert!(
        n_mv >= 16,
        "every M/V line is present (pieces after splitting): {n_mv}"
    );
    check_planar_invariants(&m, "birdBase");

    let m = mesh_file("fold-spec/box.fold");
    assert_eq!(m.vertices.len(), 39);
    assert!(m.from_3d);
    assert_eq!(m.report.faces, 42);
    // Its faces are quads and triangles; every input edge is a side of a triangle.
    assert!(m.edge_map.iter().all(|e| e.len() == 1));
}

fn all_patterns(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            all_patterns(&p, out);
        } else if matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "fold")) {
            out.push(p);
        }
    }
    out.sort();
}

#[test]
fn every_shared_pattern_meshes_validly() {
    let mut files = Vec::new();
    all_patterns(&patterns(), &mut files);
    for f in files {
        let name = f.display().to_string();
        let cp = read_file(&f, &ReadOptions::default()).unwrap();
        let m = build_mesh(&cp, &options_for(&f), &name).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            m.report.min_triangle_angle_deg > 0.0,
            "{name}: degenerate triangle"
        );
        // Every input mountain and valley edge on the paper is in the mesh, still M/V.
        for (i, e) in cp.edges.iter().enumerate() {
            if matches!(e.assignment, Assignment::Mountain | Assignment::Valley) {
                let pieces = &m.edge_map[i];
                if pieces.is_empty() {
                    continue; // merged or dropped as duplicate: counted in the report
                }
                assert!(
                    pieces
                        .iter()
                        .all(|&k| m.edges[k].assignment == e.assignment),
                    "{name}: edge {i}"
                );
            }
        }
        if !m.from_3d {
            check_planar_invariants(&m, &name);
        }
        // The app's rules (its merge, crossings, cut opening and triangulation) give a valid
        // mesh too, on every SVG (FOLD files with faces keep them either way).
        if f.extension().is_some_and(|e| e == "svg") {
            let app = options_for(&f).with_triangulation(Triangulation::App);
            let cp = read_file(
                &f,
                &ReadOptions {
                    svg: SvgReadOptions::DEFAULT.with_app_compatible(true),
                    ..Default::default()
                },
            )
            .unwrap();
            let m = build_mesh(&cp, &app, &name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(
                m.report.min_triangle_angle_deg > 0.0,
                "{name} (app): degenerate triangle"
            );
            check_planar_invariants(&m, &format!("{name} (app)"));
        }
    }
}

#[test]
fn kirigami_cuts_open() {
    let m = mesh_file("origami-simulator/Kirigami/honeycombKiri.svg");
    assert!(m.report.cut_vertices_duplicated > 0);
    check_planar_invariants(&m, "honeycombKiri");
}

#[test]
fn svg_without_border_has_no_faces() {
    let cp = read_svg(
        r##"<svg xmlns="http://www.w3.org/2000/svg"><line x1="0" y1="0" x2="9" y2="9" stroke="red"/></svg>"##,
        "open.svg",
        &SvgReadOptions::DEFAULT,
    )
    .unwrap();
    let e = build_mesh(&cp, &MeshOptions::for_svg(), "open.svg").unwrap_err();
    assert!(e.to_string().contains("open.svg") && e.to_string().contains("no faces"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random chords of a square (each from one side to another): the mesh covers the square
    /// exactly, every triangle is counter-clockwise, and Euler's formula holds.
    #[test]
    fn random_line_arrangements(chords in prop::collection::vec((0u8..4, 0.05f64..0.95, 0u8..4, 0.05f64..0.95, any::<bool>()), 1..14)) {
        let side = |s: u8, t: f64| match s { 0 => [10.0 * t, 0.0], 1 => [10.0, 10.0 * t], 2 => [10.0 * (1.0 - t), 10.0], _ => [0.0, 10.0 * (1.0 - t)] };
        let lines: Vec<_> = chords
            .iter()
            .filter(|c| c.0 != c.2)
            .map(|&(s1, t1, s2, t2, m)| (side(s1, t1), side(s2, t2), if m { Assignment::Mountain } else { Assignment::Valley }))
            .collect();
        let cp = square_with(&lines);
        let m = build_mesh(&cp, &MeshOptions::DEFAULT.with_merge_tolerance(Tolerance::Absolute(1e-7)), "random").unwrap();
        let area: f64 = m.triangles.iter().map(|&t| tri_area(&m, t)).sum();
        prop_assert!((area - 100.0).abs() < 1e-6, "area {}", area);
        check_planar_invariants(&m, "random");
    }

    /// Random star-shaped polygons with random square holes inside: the triangles cover the
    /// polygon's area minus the holes'.
    #[test]
    fn random_polygons_with_holes(radii in prop::collection::vec(0.6f64..1.0, 5..24), holes in prop::collection::vec((-0.2f64..0.2, -0.2f64..0.2), 0..3)) {
        let n = radii.len();
        let mut cp = CreasePattern { dimension: 2, ..Default::default() };
        let mut poly_area = 0.0;
        let pts: Vec<[f64; 2]> = (0..n).map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [radii[k] * 10.0 * a.cos(), radii[k] * 10.0 * a.sin()]
        }).collect();
        for k in 0..n {
            let (p, q) = (pts[k], pts[(k + 1) % n]);
            poly_area += (p[0] * q[1] - q[0] * p[1]) / 2.0;
            cp.vertices.push([p[0], p[1], 0.0]);
        }
        for k in 0..n {
            cp.edges.push(Edge { vertices: [k, (k + 1) % n], assignment: Assignment::Border, fold_angle: None });
        }
        // Non-overlapping holes: each in its own cell of a 3×3 grid around the centre.
        let mut hole_area = 0.0;
        for (i, (dx, dy)) in holes.iter().enumerate() {
            let c = [(i as f64 - 1.0) * 2.5 + dx, dy * 2.0];
            let s = 0.5;
            let base = cp.vertices.len();
            for (x, y) in [(-s, -s), (s, -s), (s, s), (-s, s)] {
                cp.vertices.push([c[0] + x, c[1] + y, 0.0]);
            }
            for k in 0..4 {
                cp.edges.push(Edge { vertices: [base + k, base + (k + 1) % 4], assignment: Assignment::Border, fold_angle: None });
            }
            hole_area += 4.0 * s * s;
        }
        let m = build_mesh(&cp, &MeshOptions::DEFAULT, "poly").unwrap();
        let area: f64 = m.triangles.iter().map(|&t| tri_area(&m, t)).sum();
        prop_assert_eq!(m.report.holes, holes.len());
        prop_assert!((area - (poly_area - hole_area)).abs() < 1e-9 * poly_area, "area {} vs {}", area, poly_area - hole_area);
        check_planar_invariants(&m, "poly");
    }
}
