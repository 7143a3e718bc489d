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
const DIFFERENT: [(&str, &str); 4] = [
    (
        "Leafy_Opus_T-69",
        "the app drops curve commands; we flatten curves",
    ),
    ("honeycombKiri", "cuts: the app opens cut edges its own way"),
    ("housePopup", "cuts: the app opens cut edges its own way"),
    (
        "huffmanTower",
        "crossing points near vertices: the app's findIntersections is not followed",
    ),
];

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

/// How far our mesh is from the app's: (largest vertex distance / sheet size, whether the
/// nearest-vertex matching is one to one, edges only the app has, edges only we have).
fn compare(path: &Path, app: &Value) -> (f64, bool, usize, usize) {
    let cp = fold_io::read_file(path, &Default::default()).unwrap();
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
    let mut worst = 0.0f64;
    let matched: Vec<usize> = av
        .iter()
        .map(|p| {
            let (j, d) = ours
                .iter()
                .enumerate()
                .map(|(j, q)| (j, (p[0] - q[0]).hypot(p[1] - q[1])))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            worst = worst.max(d / size);
            j
        })
        .collect();
    let one_to_one =
        av.len() == ours.len() && matched.iter().collect::<BTreeSet<_>>().len() == av.len();
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let app_edges: BTreeMap<(usize, usize), String> = app["edges"]
        .as_array()
        .unwrap()
        .iter()
        .zip(app["assignments"].as_array().unwrap())
        .map(|(e, s)| {
            let (a, b) = (
                e[0].as_u64().unwrap() as usize,
                e[1].as_u64().unwrap() as usize,
            );
            (key(matched[a], matched[b]), s.as_str().unwrap().to_string())
        })
        .collect();
    let our_edges: BTreeMap<(usize, usize), String> = mesh
        .edges
        .iter()
        .map(|e| {
            let s = e.assignment.letter().to_string();
            // The app writes added facet creases as F, as we do.
            (key(e.vertices[0], e.vertices[1]), s)
        })
        .collect();
    let only_app = app_edges
        .iter()
        .filter(|(k, s)| our_edges.get(k) != Some(s))
        .count();
    let only_ours = our_edges
        .iter()
        .filter(|(k, s)| app_edges.get(k) != Some(s))
        .count();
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
    assert!(same >= 24, "{same} files give the app's mesh");
}
