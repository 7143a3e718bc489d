//! `origami sweep` end to end: the run order, sweep = fold, local = sharded and merged,
//! `--resume`, failed runs as result lines, and manifest errors refused before any run.

mod common;

use assert_cmd::Command;
use common::{origami, succeeded};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn shared_patterns() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/patterns");
    assert!(p.exists(), "missing {}", p.display());
    p.canonicalize().unwrap()
}

fn miura() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets/miura.fold")
        .canonicalize()
        .unwrap()
}

/// A folder with the manifest `m` written as `manifest.json`, `patterns` linked to
/// ../shared/patterns (so the manifest's globs are relative), and a copy of the Miura-ori.
fn setup(m: &Value) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(shared_patterns(), dir.path().join("patterns")).unwrap();
    std::fs::copy(miura(), dir.path().join("miura.fold")).unwrap();
    std::fs::write(dir.path().join("manifest.json"), m.to_string()).unwrap();
    dir
}

fn lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn without_timings(mut v: Value) -> Value {
    // Timings, and the CPU kernels (they differ between hosts; the same bits whichever).
    for k in ["seconds", "steps_per_second", "run_seconds", "kernels"] {
        v.as_object_mut().unwrap().remove(k);
    }
    v
}

fn run_ok(c: &mut Command) -> String {
    let out = c.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{err}");
    err
}

/// Two inputs (two of the app's bases) and the Miura-ori, a 2 × 2 grid, short runs.
fn small_sweep() -> Value {
    json!({
        "inputs": ["patterns/origami-simulator/Bases/[bs]*Base.svg", "miura.fold"],
        "grid": {"percent": [50, -100], "fold-stiffness": [0.7, 2]},
        "options": {"steps": 300, "solver": "cpu"},
        "outputs": ["fold", "obj"]
    })
}

#[test]
fn runs_are_inputs_times_the_grid_in_order_and_each_equals_origami_fold() {
    let dir = setup(&small_sweep());
    let out = dir.path().join("out");
    run_ok(
        origami()
            .args(["sweep", "manifest.json", "--out", "out", "--jobs", "2"])
            .current_dir(dir.path()),
    );
    let r = lines(&out.join("results.jsonl"));
    // birdBase, boatBase, squareBase (the glob, sorted), then miura.fold; × 4 grid points.
    let inputs = [
        "patterns/origami-simulator/Bases/birdBase.svg",
        "patterns/origami-simulator/Bases/boatBase.svg",
        "patterns/origami-simulator/Bases/squareBase.svg",
        "miura.fold",
    ];
    let grid = [(50, 0.7), (50, 2.0), (-100, 0.7), (-100, 2.0)];
    assert_eq!(r.len(), inputs.len() * grid.len());
    for (i, l) in r.iter().enumerate() {
        assert_eq!(l["index"], json!(i), "sorted by index");
        assert_eq!(l["input"], json!(inputs[i / 4]));
        let (p, k) = grid[i % 4];
        assert_eq!(l["params"]["percent"], json!(p));
        assert_eq!(l["params"]["fold-stiffness"].as_f64(), Some(k));
        assert_eq!(l["exit"], json!(0));
        assert_eq!(l["error"], Value::Null);
        assert_eq!(l["steps"], json!(300));
        for o in l["outputs"].as_array().unwrap() {
            assert!(out.join(o.as_str().unwrap()).is_file(), "{o}");
        }
    }
    // Run 5 (boatBase at 50 % with fold stiffness 2) is `origami fold` with those options:
    // the same JSON but for timings and kernels, and the same bytes written.
    let l = &r[5];
    assert_eq!(l["input"], json!(inputs[1]));
    let fold = dir.path().join("direct.fold");
    let o = origami()
        .args([
            "fold",
            inputs[1],
            "--steps",
            "300",
            "--solver",
            "cpu",
            "--percent",
            "50",
        ])
        .args(["--fold-stiffness", "2", "--json", "--out"])
        .arg(&fold)
        .current_dir(dir.path())
        .output()
        .unwrap();
    succeeded(&o);
    let direct = without_timings(serde_json::from_slice(&o.stdout).unwrap());
    let swept = without_timings(l.clone());
    for (k, v) in direct.as_object().unwrap() {
        assert_eq!(&swept[k], v, "field {k}");
    }
    let written = out.join(l["outputs"][0].as_str().unwrap());
    assert_eq!(
        std::fs::read(&written).unwrap(),
        std::fs::read(&fold).unwrap(),
        "{} differs from origami fold's",
        written.display()
    );
    // The table: a header and one row per run, the grid values in their own columns.
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + r.len());
    assert!(
        rows[0].starts_with("index,input,param.percent,param.fold-stiffness,exit,error,outputs")
    );
    assert!(rows[6].starts_with("5,patterns/origami-simulator/Bases/boatBase.svg,50,2,0,,"));
}

#[test]
fn a_sharded_sweep_merged_equals_the_local_one_and_missing_runs_are_named() {
    let dir = setup(&small_sweep());
    run_ok(
        origami()
            .args(["sweep", "manifest.json", "--out", "local", "--jobs", "3"])
            .current_dir(dir.path()),
    );
    for k in 0..3 {
        run_ok(
            origami()
                .args(["sweep", "manifest.json", "--out", "sharded", "--jobs", "1"])
                .arg(format!("--shard={k}/3"))
                .current_dir(dir.path()),
        );
        let mine = lines(&dir.path().join(format!("sharded/results-{k}.jsonl")));
        assert!(mine.iter().all(|l| l["index"].as_u64().unwrap() % 3 == k));
    }
    run_ok(
        origami()
            .args(["sweep", "--merge", "sharded"])
            .current_dir(dir.path()),
    );
    let a: Vec<Value> = lines(&dir.path().join("local/results.jsonl"))
        .into_iter()
        .map(without_timings)
        .collect();
    let b: Vec<Value> = lines(&dir.path().join("sharded/results.jsonl"))
        .into_iter()
        .map(without_timings)
        .collect();
    assert_eq!(a.len(), 16);
    assert_eq!(a, b, "local and sharded results differ");
    // The same outputs, byte for byte.
    for l in &a {
        for o in l["outputs"].as_array().unwrap() {
            let o = o.as_str().unwrap();
            assert_eq!(
                std::fs::read(dir.path().join("local").join(o)).unwrap(),
                std::fs::read(dir.path().join("sharded").join(o)).unwrap(),
                "{o}"
            );
        }
    }
    // A lost shard: merge names the runs it lacks and fails.
    std::fs::remove_file(dir.path().join("sharded/results-1.jsonl")).unwrap();
    let o = origami()
        .args(["sweep", "--merge", "sharded"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("5 of 16 runs have no result: 1, 4, 7, 10, 13"),
        "{err}"
    );
}

#[test]
fn resume_reruns_only_what_is_missing_and_a_failed_run_is_a_line() {
    let m = json!({
        "inputs": ["miura.fold", "broken.fold"],
        "grid": {"percent": [25, 75]},
        "options": {"steps": 200, "solver": "cpu"},
        "outputs": ["fold"]
    });
    let dir = setup(&m);
    std::fs::write(
        dir.path().join("broken.fold"),
        "{\"vertices_coords\": [[0, 0]], \"edges_vertices\": [[0, 7]]}",
    )
    .unwrap();
    let err = run_ok(
        origami()
            .args(["sweep", "manifest.json", "--out", "out"])
            .current_dir(dir.path()),
    );
    assert!(err.contains("4 of 4 runs"), "{err}");
    assert!(err.contains("2 failed (runs 2, 3"), "{err}");
    let first = lines(&dir.path().join("out/results.jsonl"));
    for l in &first[2..] {
        assert_eq!(l["exit"], json!(1), "{l}");
        let e = l["error"].as_str().unwrap();
        assert!(e.contains("broken.fold"), "the error names the file: {e}");
        assert_eq!(l["outputs"], json!([]));
    }
    // Again without --resume: refused, nothing touched.
    let o = origami()
        .args(["sweep", "manifest.json", "--out", "out"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // A lost output (run 1) and a lost line (run 0, as if preempted mid-write: a cut line).
    let out1 = dir
        .path()
        .join("out")
        .join(first[1]["outputs"][0].as_str().unwrap());
    std::fs::remove_file(&out1).unwrap();
    let text = std::fs::read_to_string(dir.path().join("out/results.jsonl")).unwrap();
    let mut kept: Vec<&str> = text.lines().skip(1).collect();
    kept.push("{\"index\": 0, \"inp");
    std::fs::write(dir.path().join("out/results.jsonl"), kept.join("\n")).unwrap();
    let err = run_ok(
        origami()
            .args(["sweep", "manifest.json", "--out", "out", "--resume"])
            .current_dir(dir.path()),
    );
    // Runs 2 and 3 failed: kept (they would fail again); 0 and 1 run again.
    assert!(err.contains("2 of 4 runs already done, 2 to run"), "{err}");
    assert!(out1.is_file());
    let again: Vec<Value> = lines(&dir.path().join("out/results.jsonl"))
        .into_iter()
        .map(without_timings)
        .collect();
    let first: Vec<Value> = first.into_iter().map(without_timings).collect();
    assert_eq!(again, first);
}

/// A manifest error: exit 1, the message names the manifest and `needle`, and no run
/// started (the output folder was never made).
fn refused(m: Value, needle: &str) {
    let dir = setup(&m);
    let o = origami()
        .args(["sweep", "manifest.json", "--out", "out"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{m}: {err}");
    assert!(err.contains("manifest.json: "), "{err}");
    assert!(err.contains(needle), "{m}: wanted {needle:?} in {err}");
    assert!(!dir.path().join("out").exists(), "{m}: a run started");
}

#[test]
fn manifest_errors_are_refused_before_any_run_naming_key_and_entry() {
    let base = |grid: Value, options: Value| json!({"inputs": ["miura.fold"], "grid": grid, "options": options});
    refused(
        base(json!({"percnt": [50]}), json!({})),
        "grid.percnt[0]: unknown option \"percnt\"",
    );
    refused(
        base(json!({"percent": [50, 150]}), json!({})),
        "grid.percent[1] = 150: percent = 150 is outside -100 … 100",
    );
    refused(
        base(json!({}), json!({"damping": 0.9})),
        "options.damping = 0.9: damping = 0.9 is outside 0.01 … 0.5",
    );
    refused(
        base(json!({"solver": ["cpu", "tpu"]}), json!({})),
        "grid.solver[1] = \"tpu\": invalid value 'tpu'",
    );
    refused(
        base(json!({"time-step": [-1]}), json!({"method": "implicit"})),
        "grid.time-step[0] = -1: --time-step -1: give a time step > 0",
    );
    refused(
        base(
            json!({"until-converged": [false, true]}),
            json!({"steps": 10}),
        ),
        "run 1 (until-converged=true): the argument",
    );
    refused(
        base(json!({}), json!({"out": "x.fold"})),
        "options.out: a sweep sets --out itself",
    );
    refused(
        json!({"inputs": ["miura.fold", "nothing/*.svg"]}),
        "inputs[1] = \"nothing/*.svg\": no file matches",
    );
    refused(
        json!({"inputs": ["miura.fold"], "outputs": ["gif"]}),
        "outputs[0] = \"gif\"",
    );
    refused(
        json!({"inputs": ["miura.fold"], "grids": {}}),
        "unknown key \"grids\"",
    );
    // Outside Origami Simulator's ranges runs when the manifest says so.
    let dir = setup(&json!({
        "inputs": ["miura.fold"],
        "options": {"axial-stiffness": 1e4, "steps": 10, "solver": "cpu"},
        "allow_outside_ranges": true
    }));
    run_ok(
        origami()
            .args(["sweep", "manifest.json", "--out", "out"])
            .current_dir(dir.path()),
    );
    assert_eq!(
        lines(&dir.path().join("out/results.jsonl"))[0]["exit"],
        json!(0)
    );
}

#[test]
fn a_dry_run_lists_every_run_and_runs_none() {
    let dir = setup(&small_sweep());
    let out = origami()
        .args(["sweep", "manifest.json", "--dry-run"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    succeeded(&out);
    let runs: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(runs.len(), 16);
    assert_eq!(
        runs[5]["name"],
        json!("0005_boatBase_percent=50_fold-stiffness=2")
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("16 runs (4 inputs × 4 grid points)"));
    assert!(!dir.path().join("out").exists() && !dir.path().join("runs").exists());
}
