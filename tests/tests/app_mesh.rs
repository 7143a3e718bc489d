//! `--triangulation app` gives Origami Simulator's own mesh: every SVG the app ships
//! (`../shared/patterns/origami-simulator`), meshed with [`Triangulation::App`], against the
//! app's mesh of the same file as the app itself made it (`tests/app-meshes/`, dumped by
//! `tests/app-meshes/regenerate.sh`): the same vertices (within 1e-6 of the sheet size, the
//! browser's `f32` coordinates against our `f64` ones differ by about 1e-7), one to one, and
//! the same edges with the same assignments.

use crease_mesh::{build_mesh, MeshOptions, Triangulation};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Files with no stored app mesh, and why.
const NO_DUMP: [(&str, &str); 2] = [
    (
        "Crossing_curves",
        "run.js cannot hand the file to the app (characters outside Latin-1)",
    ),
    (
        "wavy_pleats",
        "run.js cannot hand the file to the app (characters outside Latin-1)",
    ),
];

/// Files whose app mesh is not reproduced yet, and why (see crease-mesh's crate doc).
const DIFFERENT: [(&str, &str); 1] = [(
    "housePopup",
    "a 4.9-unit crease dangling inside a face: the app leaves its free end on no triangle, \
     held by that one bar; this mesh triangulates the face around it (2 facet creases more)",
)];

/// Reading as the app does (its SVG DOM's f32 coordinates).
fn app_read() -> fold_io::ReadOptions {
    fold_io::ReadOptions {
        svg: fold_io::SvgReadOptions::DEFAULT.with_app_compatible(true),
        ..Default::default()
    }
}

fn shared() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns/origami-simulator");
    assert!(p.exists(), "missing {}", p.display());
    p
}

fn svgs(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            svgs(&p, out);
        } else if p.extension().is_some_and(|e| e == "svg") {
            out.push(p);
        }
    }
}

/// Our vertex nearest to `p`, and its distance.
fn nearest(ours: &[[f64; 2]], p: [f64; 2]) -> (usize, f64) {
    ours.iter()
        .enumerate()
        .map(|(j, q)| (j, (p[0] - q[0]).hypot(p[1] - q[1])))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap()
}

/// How far our mesh is from the app's: (largest vertex distance / sheet size, whether every
/// position holds as many vertices in both, edges only the app has, edges only we have).
fn compare(path: &Path, app: &Value) -> (f64, bool, usize, usize) {
    let cp = fold_io::read_file(path, &app_read()).unwrap();
    let options = MeshOptions::for_svg().with_triangulation(Triangulation::App);
    let mesh = build_mesh(&cp, &options, &path.display().to_string()).unwrap();
    let av: Vec<[f64; 2]> = app["vertices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect();
    let (lo, hi) = av
        .iter()
        .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        });
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    // Ours in the SVG's own y.
    let ours: Vec<[f64; 2]> = mesh.flat.iter().map(|p| [p[0], -p[1]]).collect();
    // Where a cut was opened, several vertices share a position (one copy per side), so
    // vertices are compared by position class: the first app vertex at that position
    // (within 1e-6 of the size); each class must hold as many of our vertices as of the
    // app's, and edges are compared as multisets of (class, class, assignment).
    let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-6 * size;
    let app_class: Vec<usize> = (0..av.len())
        .map(|i| (0..=i).find(|&j| close(av[j], av[i])).unwrap())
        .collect();
    let mut worst = av
        .iter()
        .map(|p| nearest(&ours, *p).1 / size)
        .fold(0.0f64, f64::max);
    let our_class: Vec<usize> = ours
        .iter()
        .map(|p| {
            let (j, d) = nearest(&av, *p);
            worst = worst.max(d / size);
            app_class[j]
        })
        .collect();
    let count = |classes: &[usize]| {
        let mut c = BTreeMap::new();
        for &k in classes {
            *c.entry(k).or_insert(0usize) += 1;
        }
        c
    };
    let one_to_one = count(&app_class) == count(&our_class);
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let mut app_edges: BTreeMap<(usize, usize, String), usize> = BTreeMap::new();
    for (e, s) in app["edges"]
        .as_array()
        .unwrap()
        .iter()
        .zip(app["assignments"].as_array().unwrap())
    {
        let (a, b) = (
            app_class[e[0].as_u64().unwrap() as usize],
            app_class[e[1].as_u64().unwrap() as usize],
        );
        let k = key(a, b);
        *app_edges
            .entry((k.0, k.1, s.as_str().unwrap().to_string()))
            .or_default() += 1;
    }
    let mut our_edges: BTreeMap<(usize, usize, String), usize> = BTreeMap::new();
    for e in &mesh.edges {
        // The app writes added facet creases as F, as we do.
        let k = key(our_class[e.vertices[0]], our_class[e.vertices[1]]);
        *our_edges
            .entry((k.0, k.1, e.assignment.letter().to_string()))
            .or_default() += 1;
    }
    let excess = |x: &BTreeMap<(usize, usize, String), usize>,
                  y: &BTreeMap<(usize, usize, String), usize>| {
        x.iter()
            .map(|(k, &n)| n.saturating_sub(y.get(k).copied().unwrap_or(0)))
            .sum::<usize>()
    };
    let only_app = excess(&app_edges, &our_edges);
    let only_ours = excess(&our_edges, &app_edges);
    if std::env::var("APP_MESH_DEBUG").is_ok_and(|v| path.to_string_lossy().contains(&v)) {
        for (k, &n) in &app_edges {
            if our_edges.get(k).copied().unwrap_or(0) < n {
                eprintln!("  app {} {:?} {:?}", k.2, av[k.0], av[k.1]);
            }
        }
        for (k, &n) in &our_edges {
            if app_edges.get(k).copied().unwrap_or(0) < n {
                eprintln!("  ours {} {:?} {:?}", k.2, av[k.0], av[k.1]);
            }
        }
    }
    (worst, one_to_one, only_app, only_ours)
}

#[test]
fn every_shipped_svg_meshes_as_origami_simulator_meshes_it() {
    let mut files = Vec::new();
    svgs(&shared(), &mut files);
    assert!(files.len() >= 30, "{} SVGs", files.len());
    let stored = Path::new(env!("CARGO_MANIFEST_DIR")).join("app-meshes");
    let mut same = 0;
    for path in &files {
        let name = path.file_stem().unwrap().to_str().unwrap();
        let dump = stored.join(format!("{name}.json"));
        if let Some((_, why)) = NO_DUMP.iter().find(|(n, _)| *n == name) {
            assert!(!dump.exists(), "{name} has a dump now: take it off NO_DUMP");
            eprintln!("{name}: no app mesh ({why})");
            continue;
        }
        let app: Value = serde_json::from_str(
            &std::fs::read_to_string(&dump)
                .unwrap_or_else(|e| panic!("{}: {e} (run regenerate.sh)", dump.display())),
        )
        .unwrap();
        let (worst, one_to_one, only_app, only_ours) = compare(path, &app);
        let line = format!(
            "{name}: vertices within {worst:.1e} of the size, one to one: {one_to_one}, edges only the app's {only_app}, only ours {only_ours}"
        );
        eprintln!("{line}");
        let exact = worst < 1e-6 && one_to_one && only_app == 0 && only_ours == 0;
        match DIFFERENT.iter().find(|(n, _)| *n == name) {
            Some((_, why)) => {
                eprintln!("  (known difference: {why})");
                assert!(!exact, "{name} matches the app now: take it off DIFFERENT");
            }
            None => {
                assert!(exact, "{line}");
                same += 1;
            }
        }
    }
    assert!(same >= 28, "{same} files give the app's mesh");
}

/// The app's mesh of an SVG and the bar-and-hinge model on it, by the app's rules.
fn app_model(cp: &fold_io::CreasePattern, name: &str) -> (crease_mesh::Mesh, bar_hinge::Model) {
    let options = MeshOptions::for_svg().with_triangulation(Triangulation::App);
    let mesh = build_mesh(cp, &options, name).unwrap();
    let model = bar_hinge::Model::new(&mesh, &Default::default()).unwrap();
    (mesh, model)
}

/// For each of `want` (flat positions, our y), the index of our vertex at it, asserting a
/// one-to-one match within 1e-6 of `size`.
fn match_vertices(ours: &[[f64; 2]], want: &[[f64; 2]], size: f64) -> Vec<usize> {
    let m: Vec<usize> = want
        .iter()
        .map(|p| {
            let (j, d) = nearest(ours, *p);
            assert!(d < 1e-6 * size, "no vertex of ours at {p:?} ({d})");
            j
        })
        .collect();
    assert_eq!(m.iter().collect::<BTreeSet<_>>().len(), want.len());
    assert_eq!(ours.len(), want.len());
    m
}

/// Largest distance between the app's nodes `want` (its frame) and ours mapped to them.
fn deviation(pos: &[glam::Vec3], map: &[usize], want: &[[f64; 3]]) -> f64 {
    want.iter()
        .zip(map)
        .map(|(w, &j)| {
            let p = pos[j].as_dvec3();
            let app = [p.x, p.z, -p.y];
            (0..3).map(|k| (app[k] - w[k]).powi(2)).sum::<f64>().sqrt()
        })
        .fold(0.0, f64::max)
}

fn xyz(v: &Value) -> Vec<[f64; 3]> {
    let a = v.as_array().unwrap();
    if a.first().is_some_and(Value::is_array) {
        a.iter()
            .map(|p| [0, 1, 2].map(|k| p[k].as_f64().unwrap()))
            .collect()
    } else {
        a.chunks(3)
            .map(|c| [0, 1, 2].map(|k| c[k].as_f64().unwrap()))
            .collect()
    }
}

/// The shared oracle cases folded from their SVG (not from the app's mesh as FOLD): the
/// app's positions within 1e-4 of the radius after 1, 2, 10, 100 and 1,000 steps. From the
/// app's own mesh the solver agrees to about 1e-5 (bar-hinge's oracle test); the mesh from
/// the SVG adds only its vertices' f32-against-f64 difference (about 1e-7 of the size).
#[test]
fn the_oracle_cases_folded_from_their_svg_give_the_app_s_positions() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns/oracle");
    for name in ["birdBase_p100", "singleCrease_p50"] {
        let exp: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(format!("{name}.expect.json"))).unwrap(),
        )
        .unwrap();
        // The SVG the app read: a shipped file, or the text the oracle carries.
        let svg = match exp["source"].as_str() {
            Some(s) => {
                std::fs::read_to_string(shared().join(s.trim_start_matches("assets/"))).unwrap()
            }
            None => exp["source"]["text"].as_str().unwrap().to_string(),
        };
        let cp = fold_io::read_svg(&svg, name, &app_read().svg).unwrap();
        let (mesh, model) = app_model(&cp, name);
        let oracle =
            fold_io::read_file(&dir.join(format!("{name}.fold")), &Default::default()).unwrap();
        let want: Vec<[f64; 2]> = oracle.vertices.iter().map(|p| [p[0], p[1]]).collect();
        // The sheet's width, for the matching tolerance.
        let size = want.iter().map(|p| p[0]).fold(f64::MIN, f64::max)
            - want.iter().map(|p| p[0]).fold(f64::MAX, f64::min);
        let map = match_vertices(&mesh.flat, &want, size);
        let scale = exp["scale"].as_f64().unwrap();
        assert!((model.scale - scale).abs() < 1e-9 * scale);
        let p = &exp["params"];
        let params = bar_hinge::Params {
            axial_stiffness: p["axialStiffness"].as_f64().unwrap() as f32,
            face_stiffness: p["faceStiffness"].as_f64().unwrap() as f32,
            fold_stiffness: p["creaseStiffness"].as_f64().unwrap() as f32,
            facet_stiffness: p["panelStiffness"].as_f64().unwrap() as f32,
            damping: p["percentDamping"].as_f64().unwrap() as f32,
            fold_percent: exp["percent"].as_f64().unwrap() as f32,
        };
        let mut s = bar_hinge::CpuSolver::new(model, params).unwrap();
        let mut marks: Vec<(u64, Vec<[f64; 3]>)> = exp["snapshots"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.parse().unwrap(), xyz(v)))
            .filter(|(k, _)| *k <= 1000)
            .collect();
        marks.sort_by_key(|m| m.0);
        assert!(marks.last().is_some_and(|m| m.0 == 1000));
        for (steps, want) in marks {
            use bar_hinge::Solver;
            s.step(steps - s.state().steps).unwrap();
            let d = deviation(&s.state().pos, &map, &want);
            eprintln!("{name} from its SVG, after {steps} steps: {d:.2e}");
            assert!(d < 1e-4, "{name} after {steps} steps: {d:e}");
        }
    }
}

/// For each app vertex, the index of ours at its position (within 1e-6 of `size`); where
/// several of ours share it (the copies of an opened cut), the one with the most neighbours
/// at the positions of the app vertex's neighbours, which must be a unique best. Asserts a
/// one-to-one match.
fn match_by_neighbours(
    mesh: &crease_mesh::Mesh,
    app_mesh: &Value,
    want: &[[f64; 2]],
    size: f64,
) -> Vec<usize> {
    let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-6 * size;
    let mut app_nb = vec![Vec::new(); want.len()];
    for e in app_mesh["edges"].as_array().unwrap() {
        let (a, b) = (
            e[0].as_u64().unwrap() as usize,
            e[1].as_u64().unwrap() as usize,
        );
        app_nb[a].push(b);
        app_nb[b].push(a);
    }
    let mut our_nb = vec![Vec::new(); mesh.flat.len()];
    for e in &mesh.edges {
        let [a, b] = e.vertices;
        our_nb[a].push(b);
        our_nb[b].push(a);
    }
    let m: Vec<usize> = (0..want.len())
        .map(|i| {
            let candidates: Vec<usize> = (0..mesh.flat.len())
                .filter(|&k| close(mesh.flat[k], want[i]))
                .collect();
            assert!(!candidates.is_empty(), "no vertex of ours at {:?}", want[i]);
            let score = |k: usize| {
                app_nb[i]
                    .iter()
                    .filter(|&&a| our_nb[k].iter().any(|&b| close(want[a], mesh.flat[b])))
                    .count()
            };
            let mut scored: Vec<(usize, usize)> =
                candidates.iter().map(|&k| (score(k), k)).collect();
            scored.sort_unstable_by(|x, y| y.cmp(x));
            assert!(
                scored.len() == 1 || scored[0].0 > scored[1].0,
                "the copies at {:?} cannot be told apart",
                want[i]
            );
            scored[0].1
        })
        .collect();
    assert_eq!(m.iter().collect::<BTreeSet<_>>().len(), want.len());
    assert_eq!(mesh.flat.len(), want.len());
    m
}

/// From flat at 100 %, the defaults, after 3,000 steps within 1e-3 of the radius of the
/// app's own state after 3,000 steps (`tests/app-meshes`, dumped by the app; a golden's
/// settings and tolerance): `huffmanWaterbomb.svg` (with this project's own mesh rules it
/// ended 7.8e-3 away, issue #18) and the kirigami `honeycombKiri.svg`, whose cuts the app
/// opens its own way.
#[test]
fn svgs_fold_as_in_the_app_from_the_app_s_mesh_rules() {
    use bar_hinge::Solver;
    let stored = Path::new(env!("CARGO_MANIFEST_DIR")).join("app-meshes");
    let read = |f: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(stored.join(f)).unwrap()).unwrap()
    };
    for (name, file) in [
        ("huffmanWaterbomb", "Tessellations/huffmanWaterbomb.svg"),
        ("honeycombKiri", "Kirigami/honeycombKiri.svg"),
    ] {
        let app_mesh = read(&format!("{name}.json"));
        let state = read(&format!("{name}_p100_3000.json"));
        let path = shared().join(file);
        let cp = fold_io::read_file(&path, &app_read()).unwrap();
        let (mesh, model) = app_model(&cp, file);
        let want: Vec<[f64; 2]> = app_mesh["vertices"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), -p[1].as_f64().unwrap()])
            .collect();
        let size = fold_io::bounding_box(&mesh.vertices)
            .map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1]))
            .unwrap();
        let map = match_by_neighbours(&mesh, &app_mesh, &want, size);
        let mut s = bar_hinge::CpuSolver::new(model, bar_hinge::Params::DEFAULT).unwrap();
        s.step(state["steps"].as_u64().unwrap()).unwrap();
        let d = deviation(&s.state().pos, &map, &xyz(&state["positions"]));
        eprintln!("{file} after 3,000 steps: {d:.2e} of the radius from the app");
        assert!(d < 1e-3, "{file}: {d:e}");
    }
}
