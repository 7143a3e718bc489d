//! fold-io against the shared patterns, round trips and every error path.

use fold_io::*;
use std::path::{Path, PathBuf};

fn patterns() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns");
    assert!(
        p.is_dir(),
        "the shared patterns must be at {} (../shared beside the repository)",
        p.display()
    );
    p
}

fn all_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            all_files(&p, out);
        } else if Format::of(&p).is_some() && p.extension().is_some_and(|e| e != "json") {
            out.push(p);
        }
    }
    out.sort();
}

fn read(rel: &str) -> CreasePattern {
    read_file(&patterns().join(rel), &ReadOptions::default()).unwrap()
}

fn count(cp: &CreasePattern, a: Assignment) -> usize {
    cp.edges.iter().filter(|e| e.assignment == a).count()
}

#[test]
fn every_shared_pattern_reads() {
    let mut files = Vec::new();
    all_files(&patterns(), &mut files);
    assert!(files.len() >= 40, "found only {} patterns", files.len());
    for f in files {
        let cp = read_file(&f, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(!cp.vertices.is_empty(), "{}", f.display());
        assert!(!cp.edges.is_empty(), "{}", f.display());
        for e in &cp.edges {
            assert!(e.vertices.iter().all(|&v| v < cp.vertices.len()));
        }
    }
}

#[test]
fn known_counts() {
    let sv = read("origami-simulator/SimpleFolds/simpleVertex.svg");
    // 10, not Origami Simulator's 9 nodes: the border path's relative `h2052.941` from x=493
    // lands on 2545.9409999999998, not the 2545.941 of the absolute corner. fold-io shares
    // only bit-equal endpoints; crease-mesh's merge tolerance joins the two.
    assert_eq!(sv.vertices.len(), 10);
    assert_eq!(
        (
            count(&sv, Assignment::Border),
            count(&sv, Assignment::Mountain),
            count(&sv, Assignment::Valley)
        ),
        (4, 2, 1)
    );
    assert_eq!(sv.view_box, Some([0.0, 0.0, 3456.0, 6912.0]));

    let bb = read("origami-simulator/Bases/birdBase.svg");
    assert_eq!(
        (
            count(&bb, Assignment::Border),
            count(&bb, Assignment::Mountain),
            count(&bb, Assignment::Valley)
        ),
        (4, 10, 6)
    );
    // Two valleys (the diagonals) have opacity 0.5: 90°.
    let half: Vec<_> = bb
        .edges
        .iter()
        .filter(|e| e.assignment == Assignment::Valley && e.fold_angle == Some(90.0))
        .collect();
    assert_eq!(half.len(), 2);

    let bx = read("fold-spec/box.fold");
    assert_eq!(
        (bx.vertices.len(), bx.edges.len(), bx.faces.len()),
        (39, 80, 42)
    );
    assert_eq!(
        (
            count(&bx, Assignment::Border),
            count(&bx, Assignment::Mountain),
            count(&bx, Assignment::Valley)
        ),
        (22, 24, 34)
    );
    assert_eq!(bx.dimension, 3);
    assert!(bx.is_folded_form());
    // No edges_foldAngle in box.fold: filled in from the assignments, with a warning.
    assert!(bx.warnings.iter().any(|w| w.contains("no edges_foldAngle")));
    assert!(bx
        .edges
        .iter()
        .all(|e| e.fold_angle == e.assignment.default_fold_angle()));
}

#[test]
fn fold_round_trip_is_identical() {
    let mut files = Vec::new();
    all_files(&patterns(), &mut files);
    for f in files.iter().filter(|f| Format::of(f) == Some(Format::Fold)) {
        let a = read_file(f, &ReadOptions::default()).unwrap();
        let text = write_fold(&a, &FoldWriteOptions::DEFAULT);
        let b = read_fold(&text, "round-trip.fold", &FoldReadOptions::DEFAULT).unwrap();
        assert_eq!(a.vertices, b.vertices, "{}", f.display());
        assert_eq!(a.edges, b.edges, "{}", f.display());
        assert_eq!(a.faces, b.faces, "{}", f.display());
        assert_eq!(a.frame_classes, b.frame_classes);
        assert_eq!(a.frame_attributes, b.frame_attributes);
        assert_eq!(a.custom, b.custom);
        assert_eq!(a.dimension, b.dimension, "{}", f.display());
        // A second write is byte-identical to the first.
        assert_eq!(text, write_fold(&b, &FoldWriteOptions::DEFAULT));
    }
}

fn rel_close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-9 * scale.max(a.abs()).max(b.abs())
}

#[test]
fn svg_fold_svg_fold_keeps_every_edge() {
    let mut files = Vec::new();
    all_files(&patterns().join("origami-simulator"), &mut files);
    let mut n = 0;
    for f in files.iter().filter(|f| Format::of(f) == Some(Format::Svg)) {
        n += 1;
        let svg = read_file(f, &ReadOptions::default()).unwrap();
        let b = read_fold(
            &write_fold(&svg, &FoldWriteOptions::DEFAULT),
            "b.fold",
            &FoldReadOptions::DEFAULT,
        )
        .unwrap();
        let c = read_svg(
            &write_svg(&b, &SvgWriteOptions::DEFAULT),
            "c.svg",
            &SvgReadOptions::DEFAULT,
        )
        .unwrap();
        let d = read_fold(
            &write_fold(&c, &FoldWriteOptions::DEFAULT),
            "d.fold",
            &FoldReadOptions::DEFAULT,
        )
        .unwrap();
        assert_eq!(b.edges.len(), d.edges.len(), "{}", f.display());
        let size = b
            .bounding_box()
            .map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1]))
            .unwrap();
        for (i, (e, g)) in b.edges.iter().zip(&d.edges).enumerate() {
            assert_eq!(e.assignment, g.assignment, "{} edge {i}", f.display());
            match (e.fold_angle, g.fold_angle) {
                (Some(x), Some(y)) => assert!(
                    rel_close(x, y, 180.0),
                    "{} edge {i}: {x} vs {y}",
                    f.display()
                ),
                (x, y) => assert_eq!(x, y, "{} edge {i}", f.display()),
            }
            for k in 0..2 {
                let p = b.vertices[e.vertices[k]];
                let q = d.vertices[g.vertices[k]];
                assert!(
                    rel_close(p[0], q[0], size) && rel_close(p[1], q[1], size),
                    "{} edge {i}",
                    f.display()
                );
            }
        }
    }
    assert!(n >= 30);
}

fn fold_err(text: &str) -> String {
    read_fold(text, "bad.fold", &FoldReadOptions::DEFAULT)
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn fold_errors_name_file_field_and_index() {
    let m = fold_err("{\"vertices_coords\": [[0,0],\n [1,0]");
    assert!(
        m.starts_with("bad.fold:2:") && m.contains("invalid JSON"),
        "{m}"
    );
    let m = fold_err("[1,2]");
    assert!(
        m.contains("bad.fold") && m.contains("not a JSON object"),
        "{m}"
    );
    let m = fold_err(r#"{"vertices_coords": [[0,0],[1,"x"]]}"#);
    assert!(
        m.contains("vertices_coords[1][1]") && m.contains("a string"),
        "{m}"
    );
    let m = fold_err(r#"{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,1],[1,2]]}"#);
    assert!(
        m.contains("edges_vertices[1][1]") && m.contains("out of range"),
        "{m}"
    );
    let m = fold_err(
        r#"{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,1]], "edges_assignment": ["B","M"]}"#,
    );
    assert!(
        m.contains("edges_assignment has 2 entries") && m.contains("edges_vertices has 1"),
        "{m}"
    );
    let m = fold_err(r#"{"vertices_coords": [[0,0],[1e999,0]]}"#);
    assert!(
        m.contains("bad.fold:1:") && m.contains("out of range"),
        "{m}"
    );
    let m = fold_err(
        r#"{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,1]], "edges_assignment": ["X"]}"#,
    );
    assert!(
        m.contains("edges_assignment[0]") && m.contains("\"X\""),
        "{m}"
    );
    let m = fold_err(r#"{"vertices_coords": []}"#);
    assert!(m.contains("needs vertices"), "{m}");
    let m = fold_err(r#"{"edges_vertices": []}"#);
    assert!(m.contains("no vertices_coords"), "{m}");
    let m = fold_err(r#"{"vertices_coords": [[0,0,0,0]]}"#);
    assert!(m.contains("vertices_coords[0] has 4"), "{m}");
    let m = fold_err(
        r#"{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,1]], "edges_foldAngle": ["a"]}"#,
    );
    assert!(m.contains("edges_foldAngle[0]"), "{m}");
    let m = fold_err(r#"{"vertices_coords": [[0,0],[1,0],[0,1]], "faces_vertices": [[0,1,-1]]}"#);
    assert!(m.contains("faces_vertices[0][2]"), "{m}");
    let m = read_fold(
        r#"{"vertices_coords": [[0,0]]}"#,
        "f.fold",
        &FoldReadOptions::DEFAULT.with_frame(2),
    )
    .unwrap_err()
    .to_string();
    assert!(m.contains("frame 2"), "{m}");
}

#[test]
fn fold_fills_in_what_files_lack() {
    let cp = read_fold(
        r#"{"vertices_coords": [[0,0],[1,0],[1,1]], "edges_vertices": [[0,1],[1,2],[2,0]]}"#,
        "f.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert!(cp
        .edges
        .iter()
        .all(|e| e.assignment == Assignment::Unassigned && e.fold_angle.is_none()));
    assert!(cp
        .warnings
        .iter()
        .any(|w| w.contains("no edges_assignment")));
    assert!(cp.faces.is_empty());
    assert!(cp.warnings.iter().any(|w| w.contains("no faces_vertices")));

    let cp = read_fold(
        r#"{"vertices_coords": [[0,0],[1,0],[1,1]], "edges_vertices": [[0,1],[1,2],[2,0]],
            "edges_assignment": ["M","V","F"], "edges_foldAngles": [-90, null, 0], "edges_lengths": [1,1,1.4]}"#,
        "f.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(cp.edges[0].fold_angle, Some(-90.0));
    assert_eq!(cp.edges[1].fold_angle, None, "null is a free hinge");
    assert!(cp.warnings.iter().any(|w| w.contains("edges_foldAngles")));
    assert!(cp.warnings.iter().any(|w| w.contains("edges_lengths")));

    let cp = read_fold(
        r#"{"vertices_coords": [[0,0],[1,0],[1,1]], "vertices_vertices": [[1,2],[0,2],[0,1]]}"#,
        "f.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(cp.edges.len(), 3);
    assert!(cp.warnings.iter().any(|w| w.contains("vertices_vertices")));

    let cp = read_fold(
        r#"{"vertices_coords": [[0,0],[1,0]], "edges_vertices": [[0,1]], "edges_assignment": ["V"]}"#,
        "f.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(cp.edges[0].fold_angle, Some(180.0));
}

#[test]
fn frames_and_custom_fields() {
    let text = r#"{
      "file_spec": 1.1, "file_creator": "test", "origami:note": {"a": [1, 2]},
      "vertices_coords": [[0,0],[1,0],[1,1]], "edges_vertices": [[0,1]], "edges_assignment": ["B"],
      "file_frames": [
        {"frame_inherit": true, "frame_parent": 0, "vertices_coords": [[0,0,1],[1,0,1],[1,1,1]],
         "frame_classes": ["foldedForm"], "my:field": 3},
        {"vertices_coords": [[5,5]]}
      ]}"#;
    let f0 = read_fold(text, "m.fold", &FoldReadOptions::DEFAULT).unwrap();
    assert_eq!(f0.vertices[2], [1.0, 1.0, 0.0]);
    assert_eq!(f0.custom.get("origami:note").unwrap()["a"][1], 2);
    let f1 = read_fold(text, "m.fold", &FoldReadOptions::DEFAULT.with_frame(1)).unwrap();
    assert_eq!(f1.vertices[2], [1.0, 1.0, 1.0]);
    assert_eq!(f1.edges.len(), 1, "edges inherited from frame 0");
    assert!(f1.is_folded_form());
    assert_eq!(f1.custom.get("my:field").unwrap(), 3);
    let f2 = read_fold(text, "m.fold", &FoldReadOptions::DEFAULT.with_frame(2)).unwrap();
    assert_eq!(f2.vertices.len(), 1);
    assert!(f2.edges.is_empty(), "frame 2 does not inherit");
    // Custom fields survive a write.
    let back = read_fold(
        &write_fold(&f0, &FoldWriteOptions::DEFAULT),
        "w.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(back.custom, f0.custom);
    assert_eq!(back.file_meta.get("file_creator").unwrap(), "test");
}

fn svg(body: &str) -> CreasePattern {
    let text = format!("<svg xmlns=\"http://www.w3.org/2000/svg\">{body}</svg>");
    read_svg(&text, "t.svg", &SvgReadOptions::DEFAULT).unwrap()
}

fn svg_err(text: &str) -> String {
    read_svg(text, "bad.svg", &SvgReadOptions::DEFAULT)
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn svg_transforms_compose_through_groups() {
    let cp = svg(r##"<g transform="translate(10,0)"><g transform="scale(2)">
            <line x1="1" y1="1" x2="2" y2="1" stroke="red" transform="rotate(90 1 1)"/></g></g>"##);
    // rotate(90 about (1,1)): (2,1) → (1,2); scale 2 → (2,2),(2,4); translate → (12,2),(12,4);
    // then y flipped.
    let e = &cp.edges[0];
    let a = cp.vertices[e.vertices[0]];
    let b = cp.vertices[e.vertices[1]];
    assert!(
        (a[0] - 12.0).abs() < 1e-12 && (a[1] + 2.0).abs() < 1e-12,
        "{a:?}"
    );
    assert!(
        (b[0] - 12.0).abs() < 1e-12 && (b[1] + 4.0).abs() < 1e-12,
        "{b:?}"
    );
    let cp = svg(
        r##"<line x1="0" y1="0" x2="0" y2="1" stroke="red" transform="matrix(1 0 1 1 0 0)"/>"##,
    );
    assert!((cp.vertices[1][0] - 1.0).abs() < 1e-12);
}

#[test]
fn svg_nested_twenty_thousand_groups_deep_reads_like_flat() {
    // Each level translates by 0.001 and the outermost sets the stroke opacity: the walk must
    // carry transforms and inherited properties through every level, without recursion (a
    // recursive reader overflowed the test thread's stack at this depth).
    let depth = 20_000;
    let body = format!(
        "<g stroke-opacity=\"0.5\">{}<line x1=\"0\" y1=\"0\" x2=\"0\" y2=\"10\" stroke=\"#00f\"/>{}</g>",
        "<g transform=\"translate(0.001 0)\">".repeat(depth),
        "</g>".repeat(depth)
    );
    let cp = svg(&body);
    assert_eq!(cp.edges.len(), 1);
    assert_eq!(cp.edges[0].fold_angle, Some(90.0));
    // 20,000 × 0.001 = 20, to within the rounding of 20,000 additions.
    let x = cp.vertices[cp.edges[0].vertices[0]][0];
    assert!((x - 20.0).abs() < 1e-9, "{x}");
}

#[test]
fn svg_css_and_inheritance() {
    let cp = svg(
        r##"<style>/* illustrator */ .st0{fill:none;stroke:#FF0000;} #v {stroke: #00f} line.y {stroke:yellow}</style>
        <g stroke="#000"><line x1="0" y1="0" x2="1" y2="0"/></g>
        <line class="st0" x1="0" y1="1" x2="1" y2="1"/>
        <line class="st0" id="v" x1="0" y1="2" x2="1" y2="2"/>
        <line class="y" x1="0" y1="3" x2="1" y2="3" stroke="red"/>
        <line class="st0" style="stroke: rgb(255, 0, 255)" x1="0" y1="4" x2="1" y2="4"/>"##,
    );
    let kinds: Vec<Assignment> = cp.edges.iter().map(|e| e.assignment).collect();
    assert_eq!(
        kinds,
        vec![
            Assignment::Border,
            Assignment::Mountain,
            Assignment::Valley,
            Assignment::Flat,
            Assignment::Unassigned
        ]
    );
}

#[test]
fn svg_opacity_multiplies_and_stroke_opacity_inherits() {
    let cp = svg(r##"<g opacity="0.5" stroke-opacity="0.5"><g opacity="0.5">
           <line x1="0" y1="0" x2="1" y2="0" stroke="blue"/>
           <line x1="0" y1="1" x2="1" y2="1" stroke="red" stroke-opacity="1"/></g></g>
           <line x1="0" y1="2" x2="1" y2="2" stroke="red" style="opacity:0.25"/>"##);
    assert_eq!(cp.edges[0].fold_angle, Some(180.0 * 0.25 * 0.5));
    assert_eq!(cp.edges[1].fold_angle, Some(-180.0 * 0.25));
    assert_eq!(cp.edges[2].fold_angle, Some(-45.0));
}

#[test]
fn svg_quarter_circle_is_flattened_within_tolerance() {
    let r = 100.0;
    for tol in [0.2, 0.01, 2.0] {
        let text = "<svg xmlns=\"http://www.w3.org/2000/svg\"><path d=\"M 100 0 A 100 100 0 0 1 0 100\" stroke=\"#000\"/></svg>";
        let cp = read_svg(
            text,
            "arc.svg",
            &SvgReadOptions::DEFAULT.with_curve_tolerance(tol),
        )
        .unwrap();
        assert!(cp.edges.len() >= 2);
        let mut worst: f64 = 0.0;
        for e in &cp.edges {
            let a = cp.vertices[e.vertices[0]];
            let b = cp.vertices[e.vertices[1]];
            for v in [a, b] {
                // Vertices lie on the circle (to f32 precision).
                let dev = ((v[0] * v[0] + v[1] * v[1]).sqrt() - r).abs();
                assert!(
                    dev < 1e-3 * r.max(tol),
                    "vertex {v:?} is {dev} off the circle"
                );
            }
            // The chord's midpoint is where it is farthest from the arc.
            let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            worst = worst.max(r - (m[0] * m[0] + m[1] * m[1]).sqrt());
        }
        // lyon flattens in f32: allow its rounding (1e-4 of the radius) above the tolerance.
        assert!(
            worst <= tol + 1e-4 * r,
            "tolerance {tol}: deviation {worst}"
        );
        assert!(
            worst > tol / 8.0,
            "tolerance {tol}: far finer ({worst}) than asked, too many segments"
        );
    }
}

#[test]
fn svg_shapes() {
    let cp = svg(
        r##"<polyline points="0,0 1,0 1,1" stroke="#000"/><polygon points="5 5 6 5 6 6" stroke="#000"/>
           <rect x="10" y="10" width="2" height="1" stroke="#000"/>
           <circle cx="0" cy="0" r="50" stroke="#000"/><ellipse cx="0" cy="0" rx="10" ry="5" stroke="#0F0"/>
           <path d="m 0 0 h 10 v 10 l -10 0 z M 20 20 Q 30 30 40 20 C 50 10 60 30 70 20" stroke="#f00"/>"##,
    );
    assert!(count(&cp, Assignment::Border) >= 2 + 3 + 4 + 8);
    assert!(count(&cp, Assignment::Cut) >= 4);
    assert!(count(&cp, Assignment::Mountain) >= 4 + 2);
}

#[test]
fn svg_warns_about_what_it_ignores() {
    let cp = svg(
        r##"<line x1="0" y1="0" x2="1" y2="0" stroke="#808080"/><line x1="0" y1="0" x2="1" y2="0" stroke="#808080"/>
           <line x1="0" y1="0" x2="1" y2="0" stroke="orange"/><line x1="0" y1="0" x2="1" y2="0"/>
           <text x="0" y="0">label</text><defs><line x1="0" y1="0" x2="9" y2="9" stroke="red"/></defs>
           <line x1="0" y1="1" x2="1" y2="1" stroke="red"/>"##,
    );
    assert_eq!(cp.edges.len(), 1, "only the red line outside defs");
    let w = cp.warnings.join("\n");
    assert!(
        w.contains("t.svg") && w.contains("ignored 4 element(s)"),
        "{w}"
    );
    assert!(
        w.contains("#808080 ×2") && w.contains("orange ×1") && w.contains("none ×1"),
        "{w}"
    );
    assert!(w.contains("<text> ×1"), "{w}");
}

#[test]
fn svg_errors_name_line_and_column() {
    let m = svg_err("<svg xmlns=\"http://www.w3.org/2000/svg\">\n<line x1=\"0\" </svg>");
    assert!(
        m.starts_with("bad.svg:2:") && m.contains("malformed XML"),
        "{m}"
    );
    let m =
        svg_err("<?xml version=\"1.0\"?>\n<!DOCTYPE svg [ <!ENTITY a \"aaaa\"> ]>\n<svg>&a;</svg>");
    assert!(m.starts_with("bad.svg:2:") && m.contains("entity"), "{m}");
    let m = svg_err("<svg>\n\n<path d=\"M 0 0 L 1 x\" stroke=\"red\"/></svg>");
    assert!(
        m.starts_with("bad.svg:3:") && m.contains("path data"),
        "{m}"
    );
    let m = svg_err("<svg><line x1=\"a\" stroke=\"red\"/></svg>");
    assert!(m.contains("x1=\"a\""), "{m}");
    let m = svg_err("<svg><line transform=\"spin(3)\" stroke=\"red\"/></svg>");
    assert!(m.contains("spin"), "{m}");
    let m = svg_err("<svg><line x1=\"0\" y1=\"0\" x2=\"1\" y2=\"1\" stroke=\"gray\"/></svg>");
    assert!(m.contains("no crease lines"), "{m}");
    let m = svg_err("<html/>");
    assert!(m.contains("no <svg>"), "{m}");
}

#[test]
fn obj_and_stl_writers() {
    let state = FoldedState {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 1.0],
        ],
        flat: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]],
        triangles: vec![[0, 1, 2], [1, 3, 2]],
        edges: vec![Edge {
            vertices: [1, 2],
            assignment: Assignment::Valley,
            fold_angle: Some(45.0),
        }],
    };
    let obj = write_obj(&state);
    assert_eq!(obj.lines().filter(|l| l.starts_with("v ")).count(), 4);
    assert_eq!(obj.lines().filter(|l| l.starts_with("vt ")).count(), 4);
    assert!(obj.contains("f 1/1 2/2 3/3"));
    assert!(obj.contains("#e 2 3 V 45"));
    for double in [false, true] {
        let stl = write_stl(&state, double);
        let n = if double { 4 } else { 2 };
        assert_eq!(stl.len(), 84 + 50 * n);
        assert_eq!(
            u32::from_le_bytes(stl[80..84].try_into().unwrap()),
            n as u32
        );
        // First triangle lies in z = 0, counter-clockwise: normal +z.
        let nz = f32::from_le_bytes(stl[92..96].try_into().unwrap());
        assert_eq!(nz, 1.0);
    }
}

#[test]
fn fold_stages_round_trip_and_bad_stages_are_refused() {
    let base = |stages: &str| {
        format!(
            r#"{{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]],
                "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
                "edges_assignment": ["B","B","B","B","V"],
                "origami:edges_foldStage": {stages}}}"#
        )
    };
    let cp = read_fold(
        &base("[null, null, 2, null, 1]"),
        "s.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(cp.edge_fold_stage, vec![None, None, Some(2), None, Some(1)]);
    assert!(
        !cp.custom.contains_key("origami:edges_foldStage"),
        "typed, not custom"
    );
    let again = read_fold(
        &write_fold(&cp, &FoldWriteOptions::default()),
        "s.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(again.edge_fold_stage, cp.edge_fold_stage);
    for (stages, want) in [
        (
            "[1, 1, 1.5, 1, 1]",
            "origami:edges_foldStage[2] = 1.5 is not a whole number",
        ),
        (
            "[1, 1, -1, 1, 1]",
            "origami:edges_foldStage[2] = -1 is not a whole number",
        ),
        (
            "[1, 1, \"2\", 1, 1]",
            "origami:edges_foldStage[2] is not a number or null",
        ),
        ("[1, 3, 3, 1, 1]", "stage 2 is missing (stages used: 1, 3)"),
        (
            "[0, 1, 1, 1, 1]",
            "origami:edges_foldStage[0] = 0: stages are numbered from 1",
        ),
        (
            "[1, 1]",
            "origami:edges_foldStage has 2 entries but there are 5 edges",
        ),
    ] {
        let m = fold_err(&base(stages));
        assert!(
            m.starts_with("bad.fold") && m.contains(want),
            "{stages}: {m}"
        );
    }
}

#[test]
fn svg_stages_inherit_from_groups_and_are_written_back() {
    let cp = svg(concat!(
        r#"<g data-stage="2"><line x1="0" y1="0" x2="1" y2="0" stroke="red"/>"#,
        r#"<line x1="0" y1="1" x2="1" y2="1" stroke="blue" data-stage="1"/></g>"#,
        r#"<line x1="0" y1="2" x2="1" y2="2" stroke="black"/>"#,
    ));
    assert_eq!(cp.edge_fold_stage, vec![Some(2), Some(1), None]);
    let back = read_svg(
        &write_svg(&cp, &SvgWriteOptions::default()),
        "back.svg",
        &SvgReadOptions::DEFAULT,
    )
    .unwrap();
    assert_eq!(back.edge_fold_stage, cp.edge_fold_stage);
    // No stage anywhere: the list stays empty.
    assert!(svg(r#"<line x1="0" y1="0" x2="1" y2="0" stroke="red"/>"#)
        .edge_fold_stage
        .is_empty());
    let m = svg_err(
        r#"<svg xmlns="http://www.w3.org/2000/svg"><line x1="0" y1="0" x2="1" y2="0" stroke="red" data-stage="two"/></svg>"#,
    );
    assert!(
        m.starts_with("bad.svg:1:") && m.contains("data-stage=\"two\""),
        "{m}"
    );
    let m = svg_err(
        r#"<svg xmlns="http://www.w3.org/2000/svg"><line x1="0" y1="0" x2="1" y2="0" stroke="red" data-stage="3"/></svg>"#,
    );
    assert!(m.contains("data-stage: stage 1 is missing"), "{m}");
}

#[test]
fn fold_frames_written_with_inheritance_read_back_frame_by_frame() {
    let cp = read_fold(
        r#"{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]],
            "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
            "edges_assignment": ["B","B","B","B","V"],
            "edges_foldAngle": [0,0,0,0,90]}"#,
        "f.fold",
        &FoldReadOptions::DEFAULT,
    )
    .unwrap();
    let frame = serde_json::json!({
        "frame_inherit": true, "frame_parent": 0,
        "vertices_coords": [[0,0,0],[1,0,0],[1,1,0.5],[0,1,0]],
        "edges_foldAngle": [0,0,0,0,45],
    });
    let text = write_fold_frames(
        &cp,
        vec![frame.clone(), frame],
        &FoldWriteOptions::default(),
    );
    let root: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(count_frames(&root), 3);
    let f2 = read_fold(&text, "f.fold", &FoldReadOptions::DEFAULT.with_frame(2)).unwrap();
    assert_eq!(f2.edges.len(), 5, "edges inherited from frame 0");
    assert_eq!(f2.edges[4].fold_angle, Some(45.0));
    assert_eq!(f2.vertices[2], [1.0, 1.0, 0.5]);
    let f0 = read_fold(&text, "f.fold", &FoldReadOptions::DEFAULT).unwrap();
    assert_eq!(f0.edges[4].fold_angle, Some(90.0));
}
