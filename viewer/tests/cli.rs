//! The `origami` binary end to end: every subcommand, every output format (re-read with
//! fold-io and checked) and the error paths.

mod common;

use assert_cmd::Command;
use common::{origami, succeeded, xdg};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn shared(rel: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/patterns")
        .join(rel);
    assert!(p.exists(), "missing {}", p.display());
    p
}

fn json_of(out: &[u8]) -> Value {
    serde_json::from_slice(out)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(out)))
}

fn gpu_required() -> bool {
    std::env::var("ORIGAMI_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

/// The JSON of a `--solver gpu` run, or `None` where it found no usable adapter (exit 4),
/// which fails the test only where a GPU is required (`ORIGAMI_REQUIRE_GPU=1`).
fn gpu_json(out: &std::process::Output) -> Option<Value> {
    if out.status.success() {
        return Some(json_of(&out.stdout));
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(!gpu_required(), "ORIGAMI_REQUIRE_GPU=1 but: {err}");
    None
}

#[test]
fn info_json_has_the_documented_fields() {
    let out = origami()
        .args(["info", "--json"])
        .arg(shared("origami-simulator/Bases/birdBase.svg"))
        .output()
        .unwrap();
    succeeded(&out);
    let v = json_of(&out.stdout);
    for k in [
        "vertices",
        "edges",
        "edges_by_assignment",
        "faces",
        "triangles",
        "facet_creases_added",
        "vertices_merged",
        "crossings_split",
        "min_triangle_angle_deg",
        "bbox",
        "warnings",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["edges_by_assignment"]["M"], 10);
    assert_eq!(v["edges_by_assignment"]["V"], 6);
    assert_eq!(v["triangles"], 16);
    // Without input: the embedded Miura-ori.
    let out = origami().args(["info", "--json"]).output().unwrap();
    assert!(out.status.success());
    assert_eq!(json_of(&out.stdout)["vertices"], 49);
    let out = origami().arg("info").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("minimum triangle angle"));
}

/// `--solver auto` takes a hardware GPU, passes over a software one (lavapipe: the CPU solver
/// is faster on the same cores) and says so, and falls back to the CPU without an adapter.
#[test]
fn auto_solver_takes_a_hardware_gpu_only() {
    let adapter = gpu_solver::GpuContext::new().ok().map(|c| c.info);
    let out = origami()
        .args(["fold", "--json", "--steps", "50"])
        .env_remove("WGPU_ADAPTER_NAME")
        .output()
        .unwrap();
    succeeded(&out);
    let solver = json_of(&out.stdout)["solver"].as_str().unwrap().to_string();
    let err = String::from_utf8_lossy(&out.stderr);
    match adapter {
        Some(a) if a.device_type != wgpu::DeviceType::Cpu => {
            assert_eq!(solver, format!("gpu:{}", a.name));
        }
        Some(a) => {
            assert_eq!(solver, "cpu");
            assert!(err.contains("software") && err.contains(&a.name), "{err}");
        }
        None => {
            assert_eq!(solver, "cpu");
            assert!(err.contains("no GPU adapter"), "{err}");
        }
    }
}

#[test]
fn fold_writes_every_format_and_they_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let f = |n: &str| dir.path().join(n);
    let out = origami()
        .args(["fold", "--solver", "cpu", "--json", "--percent", "62.5"])
        .arg(shared("origami-simulator/Bases/waterbombBase.svg"))
        .arg("--out")
        .arg(f("a.fold"))
        .arg("--out")
        .arg(f("a.svg"))
        .arg("--out")
        .arg(f("a.obj"))
        .arg("--out")
        .arg(f("a.stl"))
        .output()
        .unwrap();
    succeeded(&out);
    let v = json_of(&out.stdout);
    for k in [
        "vertices",
        "edges",
        "faces",
        "triangles",
        "beams",
        "creases",
        "steps",
        "converged",
        "solver",
        "dt",
        "seconds",
        "steps_per_second",
        "global_error_percent",
        "max_strain",
        "fold_angle_rms_error_deg",
        "kinetic_energy",
        "warnings",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert_eq!(v["solver"], "cpu");
    assert_eq!(v["converged"], true);

    // FOLD: a 3D folded form whose creases sit at 62.5 % of their targets.
    let cp = fold_io::read_file(&f("a.fold"), &Default::default()).unwrap();
    assert!(cp.is_folded_form());
    assert_eq!(cp.dimension, 3);
    assert_eq!(cp.vertices.len(), v["vertices"].as_u64().unwrap() as usize);
    assert_eq!(cp.faces.len(), v["triangles"].as_u64().unwrap() as usize);
    assert!(
        cp.vertices.iter().any(|p| p[2].abs() > 1.0),
        "it left the plane"
    );
    let flat = fold_io::read_file(
        &shared("origami-simulator/Bases/waterbombBase.svg"),
        &Default::default(),
    )
    .unwrap();
    let (lo, hi) = flat.bounding_box().unwrap();
    for p in &cp.vertices {
        // In the input's units: inside the flat sheet's extent (folding shrinks, never grows).
        assert!(
            p[0] >= lo[0] - 1.0 && p[0] <= hi[0] + 1.0,
            "{p:?} outside {lo:?}..{hi:?}"
        );
    }
    assert!(
        cp.edges
            .iter()
            .any(|e| e.fold_angle.is_some_and(|a| a.abs() > 30.0)),
        "creases folded"
    );

    // SVG: the crease pattern, same edges as the input.
    let svg = fold_io::read_file(&f("a.svg"), &Default::default()).unwrap();
    assert_eq!(svg.edges.len(), flat.edges.len());

    // OBJ: one v per vertex, one f per triangle.
    let obj = std::fs::read_to_string(f("a.obj")).unwrap();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("v ")).count(),
        cp.vertices.len()
    );
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        cp.faces.len()
    );

    // STL: 84 + 50 bytes per triangle.
    let stl = std::fs::read(f("a.stl")).unwrap();
    assert_eq!(stl.len(), 84 + 50 * cp.faces.len());
}

#[test]
fn folded_fold_has_the_current_angles() {
    // The embedded Miura-ori has an exact rigid folding: at 100 % every M/V crease reaches its
    // target, and the output's edges are the input's, in order, then the added facet creases.
    let dir = tempfile::tempdir().unwrap();
    let out = origami()
        .args(["fold", "--solver", "cpu", "--facets-as-join", "--out"])
        .arg(dir.path().join("m.fold"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let input = fold_io::read_fold(viewer::app::DEFAULT_PATTERN, "m", &Default::default()).unwrap();
    let cp = fold_io::read_file(&dir.path().join("m.fold"), &Default::default()).unwrap();
    for (i, e) in input.edges.iter().enumerate() {
        assert_eq!(cp.edges[i].assignment, e.assignment, "edge {i}");
        if let (Some(t), true) = (
            e.fold_angle,
            matches!(
                e.assignment,
                fold_io::Assignment::Mountain | fold_io::Assignment::Valley
            ),
        ) {
            let got = cp.edges[i].fold_angle.unwrap();
            assert!((got - t).abs() < 1.0, "edge {i}: {got} vs target {t}");
        }
    }
    let added = &cp.edges[input.edges.len()..];
    assert!(
        !added.is_empty()
            && added
                .iter()
                .all(|e| e.assignment == fold_io::Assignment::Join)
    );
}

#[test]
fn steps_zero_writes_the_starting_state() {
    let dir = tempfile::tempdir().unwrap();
    let out = origami()
        .args(["fold", "--solver", "cpu", "--steps", "0", "--json", "--out"])
        .arg(dir.path().join("flat.fold"))
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(json_of(&out.stdout)["steps"], 0);
    let cp = fold_io::read_file(&dir.path().join("flat.fold"), &Default::default()).unwrap();
    assert!(cp.vertices.iter().all(|p| p[2].abs() < 1e-9), "still flat");
    // The embedded pattern's vertices come first, in order.
    let embedded =
        fold_io::read_fold(viewer::app::DEFAULT_PATTERN, "m", &Default::default()).unwrap();
    for (a, b) in embedded.vertices.iter().zip(&cp.vertices) {
        assert!((a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5);
    }
}

#[test]
fn max_steps_unconverged_is_a_warning_not_an_error() {
    let out = origami()
        .args([
            "fold",
            "--solver",
            "cpu",
            "--until-converged",
            "--max-steps",
            "50",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v = json_of(&out.stdout);
    assert_eq!(v["converged"], false);
    assert_eq!(v["stop_reason"], "max_steps");
    assert_eq!(v["steps"], 50);
    assert!(v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("not converged")));
}

#[test]
fn stop_reason_says_why_a_run_stopped() {
    let run = |args: &[&str]| {
        let out = origami()
            .args(["fold", "--solver", "cpu", "--json"])
            .args(args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        json_of(&out.stdout)
    };
    // The embedded Miura-ori settles at the defaults.
    let v = run(&[]);
    assert_eq!(
        (v["stop_reason"].as_str(), v["converged"].as_bool()),
        (Some("converged"), Some(true))
    );
    // A time budget of zero stops before the first batch: a warning, exit 0, no steps.
    let v = run(&["--max-seconds", "0"]);
    assert_eq!(v["stop_reason"], "max_seconds");
    assert_eq!(v["converged"], false);
    assert_eq!(v["steps"], 0);
    // --steps N runs exactly N steps, whatever the convergence test would say.
    let v = run(&["--steps", "123"]);
    assert_eq!(
        (v["stop_reason"].as_str(), v["steps"].as_u64()),
        (Some("steps"), Some(123))
    );
    // Bad budgets are usage errors.
    let out = origami()
        .args(["fold", "--max-seconds", "-1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = origami()
        .args(["fold", "--steps", "5", "--max-seconds", "1"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "--max-seconds conflicts with --steps"
    );
}

#[test]
fn errors_are_one_line_and_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.fold");
    std::fs::write(
        &bad,
        r#"{"vertices_coords": [[0,0]], "edges_vertices": [[0,3]]}"#,
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str, i32)> = vec![
        (
            vec!["fold".into(), "/no/such/file.fold".into()],
            "/no/such/file.fold",
            1,
        ),
        (
            vec!["fold".into(), bad.display().to_string()],
            "edges_vertices[0][1]",
            1,
        ),
        (vec!["info".into(), "notes.txt".into()], "unknown format", 1),
        (
            vec!["fold".into(), "--percent".into(), "abc".into()],
            "abc",
            2,
        ),
        (
            vec![
                "fold".into(),
                "--damping".into(),
                "-1".into(),
                "--solver".into(),
                "cpu".into(),
            ],
            "damping",
            1,
        ),
        (
            vec!["fold".into(), "--out".into(), "x.docx".into()],
            "unknown output format",
            1,
        ),
        (
            vec![
                "fold".into(),
                "--solver".into(),
                "cpu".into(),
                "--face-stiffness".into(),
                "2e6".into(),
                "--steps".into(),
                "3000".into(),
            ],
            "diverged",
            3,
        ),
    ];
    for (args, needle, code) in cases {
        let out = origami().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        if code != 2 {
            assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        }
    }
}

fn png_pixels(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    assert!(ch == 3 || ch == 4, "RGB or RGBA");
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let px = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

/// Renders need an adapter; without one (and without ORIGAMI_REQUIRE_GPU=1) they are skipped.
fn render(args: &[&str], out: &Path) -> bool {
    let o = origami()
        .arg("render")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        if !gpu_required() && err.contains("no GPU adapter") {
            eprintln!("skipped: {err}");
            return false;
        }
        panic!("render failed: {err}");
    }
    true
}

#[test]
fn render_shows_the_model_in_its_colours() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.png");
    if !render(&["--solver", "cpu", "--size", "320x200"], &out) {
        return;
    }
    let (w, h, px) = png_pixels(&out);
    assert_eq!((w, h), (320, 200));
    let bg = px[0];
    let differ = px.iter().filter(|p| **p != bg).count();
    assert!(
        differ > px.len() / 20,
        "only {differ} pixels differ from the background"
    );
    // The front colour #ec008b, shaded: strongly red-magenta pixels.
    let magenta = px
        .iter()
        .filter(|p| p[0] > 120 && p[1] < 40 && p[2] > 60 && p[2] < p[0])
        .count();
    assert!(magenta > 100, "no front-coloured pixels ({magenta})");
}

#[test]
fn strain_mode_shows_red_on_an_overstrained_pattern() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.png");
    // Four valleys at one vertex cannot fold without stretching the paper: driven hard with
    // soft bars, the strain passes the 1 % clip.
    let svg = dir.path().join("valleys.svg");
    std::fs::write(&svg, r##"<svg xmlns="http://www.w3.org/2000/svg"><rect x="0" y="0" width="100" height="100" stroke="#000"/>
        <line x1="0" y1="0" x2="100" y2="100" stroke="#00f"/><line x1="100" y1="0" x2="0" y2="100" stroke="#00f"/></svg>"##).unwrap();
    let svg = svg.display().to_string();
    if !render(
        &[
            svg.as_str(),
            "--solver",
            "cpu",
            "--steps",
            "3000",
            "--axial-stiffness",
            "10",
            "--fold-stiffness",
            "3",
            "--strain",
            "--strain-clip",
            "1",
            "--size",
            "256x256",
            "--view",
            "top",
        ],
        &out,
    ) {
        return;
    }
    let (_, _, px) = png_pixels(&out);
    let red = px
        .iter()
        .filter(|p| p[0] > 150 && p[1] < 60 && p[2] < 60)
        .count();
    assert!(red > 50, "no red strain pixels ({red})");
}

#[test]
fn fold_png_output_and_view_without_display() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.png");
    let o = origami()
        .args(["fold", "--solver", "cpu", "--steps", "200", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    if o.status.success() {
        let (w, h, _) = png_pixels(&out);
        assert_eq!((w, h), (1024, 768));
    } else {
        assert!(!gpu_required(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // No display: one line pointing to render / fold.
    let o = origami()
        .arg("view")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("render") && err.contains("fold"), "{err}");
}

/// A command that runs the window: directly when there is a display, under `xvfb-run`
/// (Debian's `xvfb` package) when there is none; `None` when neither (a failure when
/// `ORIGAMI_REQUIRE_GPU=1`).
fn window_command() -> Option<Command> {
    let has_display =
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    let xvfb = !has_display
        && std::process::Command::new("xvfb-run")
            .arg("--help")
            .output()
            .is_ok();
    if !has_display && !xvfb {
        assert!(
            !gpu_required(),
            "ORIGAMI_REQUIRE_GPU=1 but there is no display and no xvfb-run to make one"
        );
        eprintln!("skipped: no display and no xvfb-run");
        return None;
    }
    Some(if xvfb {
        let mut c = Command::new("xvfb-run");
        c.args(["-a", "-s", "-screen 0 1280x1024x24"])
            .arg(assert_cmd::cargo::cargo_bin("origami"))
            .env("XDG_RUNTIME_DIR", xdg());
        c
    } else {
        origami()
    })
}

/// Runs `origami view ARGS --screenshot-after 20 SHOT` and checks that the picture shows the
/// model (not blank, the model's front or back colour on more than 500 pixels); returns the
/// run's stderr and the picture.
fn window_shot(mut cmd: Command, args: &[&str], shot: &Path) -> (String, (u32, u32, Vec<[u8; 3]>)) {
    let o = cmd
        .arg("view")
        .args(args)
        .args(["--screenshot-after", "20"])
        .arg(shot)
        .timeout(std::time::Duration::from_secs(120))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{args:?}: {err}");
    let (w, h, px) = png_pixels(shot);
    assert!(w > 100 && h > 100);
    let first = px[0];
    assert!(px.iter().any(|p| *p != first), "{args:?}: blank screenshot");
    let magenta = px
        .iter()
        .filter(|p| p[0] > 120 && p[1] < 40 && p[2] > 60 && p[2] < p[0])
        .count();
    let grey = px
        .iter()
        .filter(|p| p[0] > 150 && p[0] == p[1] && p[1] == p[2] && p[0] < 235)
        .count();
    assert!(
        magenta + grey > 500,
        "{args:?}: no model colour in the screenshot ({magenta} front, {grey} back pixels)"
    );
    (err, (w, h, px))
}

/// The window, for real: under Xvfb with Mesa's software Vulkan (CI runs the tests under
/// `xvfb-run`), `view --screenshot-after N FILE` saves the window's contents and exits; with
/// `--solver gpu` the mesh is drawn from the GPU solver's own position buffer, with `cpu` from
/// positions uploaded each frame, and the two pictures agree.
#[test]
fn window_screenshot_shows_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let shoot = |solver: &str| {
        let cmd = window_command()?;
        let shot = dir.path().join(format!("window-{solver}.png"));
        // The bird base's vertices are listed in an order the solvers renumber
        // (bar_hinge::order), so the GPU's position buffer goes through its model-order copy.
        let bird = shared("origami-simulator/Bases/birdBase.svg");
        let bird = bird.to_str().unwrap();
        Some(window_shot(cmd, &[bird, "--solver", solver], &shot).1)
    };
    let Some(gpu) = shoot("gpu") else { return };
    let cpu = shoot("cpu").unwrap();
    assert_eq!((gpu.0, gpu.1), (cpu.0, cpu.1));
    // Same steps on both (the frames step a fixed count), positions within f32 rounding of
    // each other: only pixels on an edge may differ (measured: 0.12 % of them). A position
    // buffer in the wrong order draws other triangles (measured: 1.8 % of the picture, the
    // model covering a part of it); the bound, 0.5 %, is 4× from both.
    let differ = gpu
        .2
        .iter()
        .zip(&cpu.2)
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 24))
        .count();
    eprintln!("{differ} of {} pixels differ", gpu.2.len());
    assert!(
        differ * 200 < gpu.2.len(),
        "{differ} of {} pixels differ between the GPU and the CPU solver's pictures",
        gpu.2.len()
    );
}

/// The window with `--contact`: it starts with contact on, folds on the solver asked for
/// (here the GPU's, without a note that it went to the CPU) and draws the model;
/// `--thickness` needs `--contact` and a positive value, checked before any window opens.
#[test]
fn window_starts_with_contact_on() {
    for (args, want) in [
        (
            &["--thickness", "0.5"][..],
            "--thickness belongs to --contact",
        ),
        (
            &["--contact", "--thickness", "-1"][..],
            "give a thickness > 0",
        ),
    ] {
        let o = origami().arg("view").args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: a usage error");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
    }
    let Some(cmd) = window_command() else { return };
    let dir = tempfile::tempdir().unwrap();
    let crane = shared("origami-simulator/Origami/traditionalCrane.svg");
    let (err, _) = window_shot(
        cmd,
        &[
            crane.to_str().unwrap(),
            "--contact",
            "--thickness",
            "2",
            "--solver",
            "gpu",
        ],
        &dir.path().join("contact.png"),
    );
    assert!(!err.contains("CPU solver"), "{err}");
}

#[test]
fn implicit_method_folds_and_writes_a_load_curve() {
    // The embedded Miura-ori by Newton: converged, iterations reported as steps, its exact
    // angles reached.
    let out = origami()
        .args(["fold", "--method", "implicit", "--json"])
        .output()
        .unwrap();
    succeeded(&out);
    let v = json_of(&out.stdout);
    assert_eq!(v["method"], "implicit");
    assert_eq!(v["converged"], true);
    assert_eq!(v["steps"], v["iterations"]);
    let it = v["iterations"].as_u64().unwrap();
    assert!(it > 0 && it < 200, "{it} iterations");
    assert!(v["residual"].as_f64().unwrap() < 1e-6);
    assert!(v["fold_angle_rms_error_deg"].as_f64().unwrap() < 0.05);
    assert!(v["increments"].as_u64().unwrap() >= 1);
    assert_eq!(
        v["linear_iterations"], 0,
        "direct solves take no linear iterations"
    );
    let out = origami()
        .args(["fold", "--method", "implicit", "--linear", "cg", "--json"])
        .output()
        .unwrap();
    let c = json_of(&out.stdout);
    assert_eq!(c["converged"], true);
    assert!(c["linear_iterations"].as_u64().unwrap() > 0);

    // A cantilever with a tip force, ramped over 3 steps: one curve line per step, the load
    // factor rising to 1, the reaction balancing the load.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cantilever.fold");
    std::fs::write(
        &file,
        r#"{"vertices_coords": [[0,0],[0,1],[-1,0.5],[1,0.5]],
        "edges_vertices": [[0,1],[1,2],[2,0],[0,3],[3,1]],
        "edges_assignment": ["V","B","B","B","B"], "edges_foldAngle": [0,null,null,null,null],
        "faces_vertices": [[0,1,2],[0,3,1]],
        "origami:vertices_fixed": [true,true,true,false],
        "origami:vertices_force": [null,null,null,[0,0,0.002]]}"#,
    )
    .unwrap();
    let curve = dir.path().join("curve.jsonl");
    let folded = dir.path().join("out.fold");
    let out = origami()
        .arg("fold")
        .arg(&file)
        .args(["--method", "implicit", "--load-steps", "3", "--curve"])
        .arg(&curve)
        .arg("--out")
        .arg(&folded)
        .output()
        .unwrap();
    succeeded(&out);
    let lines: Vec<Value> = std::fs::read_to_string(&curve)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    let lf: Vec<f64> = lines
        .iter()
        .map(|l| l["load_factor"].as_f64().unwrap())
        .collect();
    assert!(lf.windows(2).all(|w| w[0] < w[1]) && (lf[2] - 1.0).abs() < 1e-12);
    let last = &lines[2];
    assert!(
        (last["reaction"][2].as_f64().unwrap() + 0.002).abs() < 1e-8,
        "{last}"
    );
    assert!(last["displacement"].as_f64().unwrap() > 0.0);
    // The loads are written back with the folded form.
    let back = std::fs::read_to_string(&folded).unwrap();
    assert!(back.contains("origami:vertices_force"));

    // The direct solve is CPU-only: asked for on the GPU, a usage error that says so; and
    // --linear belongs to the implicit method.
    for args in [
        &[
            "--method", "implicit", "--solver", "gpu", "--linear", "direct",
        ][..],
        &["--linear", "cg"][..],
    ] {
        let out = origami().arg("fold").args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--linear"), "{err}");
    }
}

#[test]
fn implicit_method_runs_its_conjugate_gradients_on_the_gpu() {
    // The embedded Miura-ori, Newton's steps solved by CG on the GPU: the same fold as
    // with CG on the CPU, the adapter named.
    let run = |solver: &str| {
        origami()
            .args(["fold", "--method", "implicit", "--linear", "cg", "--json"])
            .args(["--solver", solver])
            .output()
            .unwrap()
    };
    // No adapter, or one without f64: skipped unless a GPU is required.
    let Some(g) = gpu_json(&run("gpu")) else {
        return;
    };
    let c = json_of(&run("cpu").stdout);
    assert!(g["solver"].as_str().unwrap().starts_with("gpu:"), "{g}");
    assert_eq!(c["solver"], "cpu");
    assert_eq!(g["converged"], true);
    assert_eq!(g["iterations"], c["iterations"]);
    let (lg, lc) = (
        g["linear_iterations"].as_f64().unwrap(),
        c["linear_iterations"].as_f64().unwrap(),
    );
    // The same iteration, sums in another order. The last Newton steps solve for
    // right-hand sides near 1e-12, where the CG count to 1e-10 depends on the rounding
    // (measured on lavapipe: 3,850 against 3,333): within 25 % over the whole solve. One
    // well-posed system gives equal counts (gpu-solver's tests).
    assert!((lg - lc).abs() <= 0.25 * lc, "{lg} against {lc}");
    // Exact rigid foldings reached both ways (within the CLI's report precision).
    for v in [&g, &c] {
        assert!(
            v["fold_angle_rms_error_deg"].as_f64().unwrap() < 0.05,
            "{v}"
        );
    }
}

#[test]
fn triangulation_app_is_one_flag_away_on_every_subcommand() {
    // The frog base: the app removes its four nearly straight degree-2 vertices and meshes
    // 25 vertices and 56 edges (its own dump, tests/app-meshes/frogBase.json); by default
    // they stay (29, 68).
    let frog = shared("origami-simulator/Bases/frogBase.svg");
    let counts = |t: &str| {
        let out = origami()
            .args(["info", "--json", "--triangulation", t])
            .arg(&frog)
            .output()
            .unwrap();
        succeeded(&out);
        let v = json_of(&out.stdout);
        (
            v["mesh_vertices"].as_u64().unwrap(),
            v["mesh_edges"].as_u64().unwrap(),
        )
    };
    assert_eq!(counts("app"), (25, 56));
    assert_eq!(counts("delaunay"), (29, 68));
    // fold, render and animate take it with the other fold options; view parses it too
    // (its error here is the missing display, not the flag).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f.fold");
    let r = origami()
        .arg("fold")
        .arg(&frog)
        .args(["--steps", "0", "--triangulation", "app", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    succeeded(&r);
    let folded: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(folded["vertices_coords"].as_array().unwrap().len(), 25);
    for sub in ["render", "animate"] {
        let r = origami().args([sub, "--help"]).output().unwrap();
        assert!(
            String::from_utf8_lossy(&r.stdout).contains("--triangulation"),
            "{sub}"
        );
    }
    let r = origami()
        .args(["view", "--triangulation", "app"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(
        r.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
}

#[test]
fn info_counts_the_fold_stages() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("staged.fold");
    std::fs::write(
        &f,
        r#"{"vertices_coords": [[0,0],[1,0],[1,1],[0,1]],
            "edges_vertices": [[0,1],[1,2],[2,3],[3,0],[0,2]],
            "edges_assignment": ["B","B","B","B","V"],
            "origami:edges_foldStage": [null,null,null,null,1]}"#,
    )
    .unwrap();
    let out = origami().args(["info", "--json"]).arg(&f).output().unwrap();
    succeeded(&out);
    assert_eq!(json_of(&out.stdout)["fold_stages"], 1);
    let out = origami()
        .args(["info", "--json"])
        .arg(shared("origami-simulator/Bases/birdBase.svg"))
        .output()
        .unwrap();
    assert_eq!(json_of(&out.stdout)["fold_stages"], 0);
}

#[test]
fn contact_folds_a_bird_base_without_crossings_and_reports_its_distances() {
    let bird = shared("origami-simulator/Bases/birdBase.svg");
    let run = |args: &[&str]| -> Value {
        let out = origami()
            .arg("fold")
            .arg(&bird)
            .args(args)
            .arg("--json")
            .output()
            .unwrap();
        succeeded(&out);
        serde_json::from_slice(&out.stdout).unwrap()
    };
    for method in ["implicit", "explicit"] {
        let v = run(&["--method", method, "--contact", "--solver", "cpu"]);
        assert_eq!(v["intersecting_pairs"], 0, "{method}: {v}");
        // Both converge (the explicit run in 5,300 steps): nothing to settle.
        assert_eq!(v["stop_reason"], "converged", "{method}: {v}");
        assert!(v.get("settle_iterations").is_none(), "{method}: {v}");
        let h = v["thickness"].as_f64().unwrap();
        let d = v["min_distance"].as_f64().unwrap();
        // Input units (the SVG's): the default thickness is 0.25 % of the radius.
        assert!(d >= 0.5 * h && d < h, "{method}: {d} for {h}");
        assert!(v["contact_pairs"].as_u64().unwrap() > 0, "{method}: {v}");
        // A thicker sheet stays thicker apart.
        let w = run(&[
            "--method",
            method,
            "--contact",
            "--thickness",
            &format!("{}", 2.0 * h),
        ]);
        assert!(w["min_distance"].as_f64().unwrap() >= h, "{method}: {w}");
    }
    // --thickness 0 is contact off: the same fold as without --contact.
    let off = run(&["--method", "implicit", "--contact", "--thickness", "0"]);
    let plain = run(&["--method", "implicit"]);
    assert_eq!(
        off["fold_angle_rms_error_deg"],
        plain["fold_angle_rms_error_deg"]
    );
    assert_eq!(off["iterations"], plain["iterations"]);
    // Without contact the explicit dynamics let layers cross: the count is not vacuous.
    assert!(run(&[])["intersecting_pairs"].as_u64().unwrap() > 0);
    // Usage errors: --thickness needs --contact; a negative one.
    for (args, says) in [
        (&["--thickness", "1"][..], "--contact"),
        (&["--contact", "--thickness", "-1"][..], "--thickness"),
    ] {
        let out = origami()
            .arg("fold")
            .arg(&bird)
            .args(args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{err}");
    }
}

/// `origami fold FILE --contact --json ARGS`, which must succeed: its object and its stderr.
fn contact_fold(file: &Path, args: &[&str]) -> (Value, String) {
    let out = origami()
        .arg("fold")
        .arg(file)
        .args(["--contact", "--json"])
        .args(args)
        .output()
        .unwrap();
    succeeded(&out);
    (
        json_of(&out.stdout),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// What every settled run reports: settled, converged, at rest, no crossing pair.
fn assert_settled(v: &Value) {
    assert_eq!(v["stop_reason"], "settled", "{v}");
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["kinetic_energy"], 0.0, "{v}");
    assert_eq!(v["intersecting_pairs"], 0, "{v}");
}

/// An explicit run with contact that stagnates is settled by Newton's method from where it
/// hovers (`simpleVertex.svg`'s runs stagnate after 40,000 steps): `stop_reason` "settled",
/// converged, at rest, no crossing pair, every pair at least h/2 apart, the `settle_*` fields
/// filled in, and the implicit method's own fold (the same equilibrium: 1e-3°); with
/// `--no-settle` the explicit state is kept, as a warning that points to the implicit method.
#[test]
fn a_stagnating_contact_run_is_settled_to_its_static_equilibrium() {
    let file = shared("origami-simulator/SimpleFolds/simpleVertex.svg");
    let run = |args: &[&str]| contact_fold(&file, args);
    let (v, err) = run(&["--solver", "cpu"]);
    assert_settled(&v);
    assert_eq!(v["warnings"].as_array().unwrap().len(), 0, "{v}");
    let (h, d) = (
        v["thickness"].as_f64().unwrap(),
        v["min_distance"].as_f64().unwrap(),
    );
    assert!(d >= 0.5 * h && d < h, "{d} for {h}");
    assert_eq!(v["settle_converged"], true, "{v}");
    assert!(v["settle_iterations"].as_u64().unwrap() >= 1, "{v}");
    assert!(v["settle_residual"].as_f64().unwrap() <= 1e-6, "{v}");
    assert!(err.contains("settled to the static equilibrium"), "{err}");
    let rms = v["fold_angle_rms_error_deg"].as_f64().unwrap();
    let before = v["fold_angle_rms_error_deg_before_settle"]
        .as_f64()
        .unwrap();
    assert!((rms - before).abs() <= 1.0, "{before}° → {rms}°");
    let (implicit, _) = run(&["--method", "implicit"]);
    let theirs = implicit["fold_angle_rms_error_deg"].as_f64().unwrap();
    assert!((rms - theirs).abs() <= 1e-3, "{rms}° against {theirs}°");
    assert!(implicit.get("settle_iterations").is_none(), "{implicit}");

    let (kept, _) = run(&["--solver", "cpu", "--no-settle"]);
    assert_eq!(kept["stop_reason"], "stagnated", "{kept}");
    assert_eq!(kept["converged"], false, "{kept}");
    assert!(kept.get("settle_iterations").is_none(), "{kept}");
    assert!(kept["kinetic_energy"].as_f64().unwrap() > 0.0, "{kept}");
    assert_eq!(kept["fold_angle_rms_error_deg"].as_f64().unwrap(), before);
    let w = kept["warnings"][0].as_str().unwrap();
    assert!(
        w.contains("stagnated") && w.contains("--method implicit"),
        "{w}"
    );
    // --no-settle where nothing is settled: a usage error, not an ignored flag.
    for args in [
        &["fold", "--no-settle"][..],
        &["fold", "--contact", "--method", "implicit", "--no-settle"][..],
        &["animate", "--contact", "--no-settle", "--out", "x.gif"][..],
    ] {
        let out = origami().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--no-settle"), "{args:?}: {err}");
    }
}

/// An explicit run with contact that runs out of its `--max-steps` is settled too, and from
/// far off: `birdBase.svg` stopped after 300 steps, 74° from its targets, ends at rest on
/// the fold its run to convergence reaches (5,300 steps): the fold-angle error within 0.05°
/// of it (measured 0.005°; the flat sheet is 166° away), no crossing pair, every pair at
/// least h/2 apart. `--no-settle` keeps the 300-step state as `max_steps`; a run out of
/// time (`--max-seconds 0`) is not settled.
#[test]
fn a_contact_run_out_of_steps_is_settled_but_not_one_out_of_time() {
    let file = shared("origami-simulator/Bases/birdBase.svg");
    let run = |args: &[&str]| contact_fold(&file, &[&["--solver", "cpu"], args].concat());
    let (v, err) = run(&["--max-steps", "300"]);
    assert_settled(&v);
    assert_eq!(v["steps"], 300, "{v}");
    assert_eq!(v["settle_converged"], true, "{v}");
    assert!(v["settle_residual"].as_f64().unwrap() <= 1e-6, "{v}");
    assert!(err.contains("ran out of its 300 steps"), "{err}");
    let (h, d) = (
        v["thickness"].as_f64().unwrap(),
        v["min_distance"].as_f64().unwrap(),
    );
    assert!(d >= 0.5 * h, "{d} for {h}");
    let before = v["fold_angle_rms_error_deg_before_settle"]
        .as_f64()
        .unwrap();
    assert!(
        before > 30.0,
        "the 300-step state is still folding: {before}°"
    );
    let (full, _) = run(&[]);
    assert_eq!(full["stop_reason"], "converged", "{full}");
    let (a, b) = (
        v["fold_angle_rms_error_deg"].as_f64().unwrap(),
        full["fold_angle_rms_error_deg"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 0.05, "settled {a}° against converged {b}°");

    let (kept, _) = run(&["--max-steps", "300", "--no-settle"]);
    assert_eq!(kept["stop_reason"], "max_steps", "{kept}");
    assert_eq!(kept["fold_angle_rms_error_deg"].as_f64().unwrap(), before);
    assert!(kept.get("settle_iterations").is_none(), "{kept}");
    let w = kept["warnings"][0].as_str().unwrap();
    assert!(w.contains("ran out of steps"), "{w}");

    let (timed, _) = run(&["--max-seconds", "0"]);
    assert_eq!(timed["stop_reason"], "max_seconds", "{timed}");
    assert!(timed.get("settle_iterations").is_none(), "{timed}");
}

/// Contact on a FOLD file's folded form: `fold-spec/box.fold` gives only the folded box,
/// whose tucked flaps lie on its walls (0 apart), so the pairs of those layers are within
/// the thickness at rest and contact leaves them out as neighbours on the paper. That is
/// said, not silent: a warning names the file, the number of such pairs and one of them;
/// a flat crease pattern (`birdBase.svg`) has none, and neither has the box without
/// `--contact`.
#[test]
fn contact_on_a_folded_form_warns_of_the_layers_it_cannot_keep_apart() {
    let warnings = |file: &str, contact: bool| -> Vec<String> {
        let out = origami()
            .arg("fold")
            .arg(shared(file))
            .args(["--steps", "0", "--json", "--solver", "cpu"])
            .args(contact.then_some("--contact"))
            .output()
            .unwrap();
        succeeded(&out);
        json_of(&out.stdout)["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w.as_str().unwrap().to_string())
            .filter(|w| w.contains("pairs of layers"))
            .collect()
    };
    let w = warnings("fold-spec/box.fold", true);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("box.fold") && w[0].contains("vertex"),
        "{}",
        w[0]
    );
    let n: usize = w[0]
        .split("with contact, ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert!(n > 0, "{}", w[0]);
    assert!(warnings("fold-spec/box.fold", false).is_empty());
    assert!(warnings("origami-simulator/Bases/birdBase.svg", true).is_empty());
}

/// The same on the GPU solver: its explicit run with contact stagnates too, and settling
/// from where it hovers ends at the CPU run's equilibrium (the fold-angle error to 1e-3°;
/// the two differ in their last digits on lavapipe, 2.6855827° each).
#[test]
fn a_stagnating_contact_run_on_the_gpu_is_settled_as_on_the_cpu() {
    let file = shared("origami-simulator/SimpleFolds/simpleVertex.svg");
    let run = |solver: &str| {
        origami()
            .arg("fold")
            .arg(&file)
            .args(["--contact", "--json", "--solver", solver])
            .output()
            .unwrap()
    };
    let Some(gpu) = gpu_json(&run("gpu")) else {
        return;
    };
    assert!(gpu["solver"].as_str().unwrap().starts_with("gpu:"), "{gpu}");
    assert_eq!(gpu["stop_reason"], "settled", "{gpu}");
    assert_eq!(gpu["settle_converged"], true, "{gpu}");
    assert_eq!(gpu["intersecting_pairs"], 0, "{gpu}");
    let cpu = run("cpu");
    succeeded(&cpu);
    let cpu = json_of(&cpu.stdout);
    let (a, b) = (
        gpu["fold_angle_rms_error_deg"].as_f64().unwrap(),
        cpu["fold_angle_rms_error_deg"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-3, "gpu {a}° against cpu {b}°");
}

/// `--contact --solver gpu`: the explicit method with contact on the GPU, no crossing pair,
/// every pair at least h/2 apart, the adapter named.
#[test]
fn contact_folds_on_the_gpu_solver() {
    let bird = shared("origami-simulator/Bases/birdBase.svg");
    let out = origami()
        .arg("fold")
        .arg(&bird)
        .args(["--contact", "--solver", "gpu", "--steps", "15000", "--json"])
        .output()
        .unwrap();
    let Some(v) = gpu_json(&out) else {
        return;
    };
    assert!(v["solver"].as_str().unwrap().starts_with("gpu:"), "{v}");
    assert_eq!(v["intersecting_pairs"], 0, "{v}");
    let h = v["thickness"].as_f64().unwrap();
    let d = v["min_distance"].as_f64().unwrap();
    assert!(d >= 0.5 * h && d < h, "{d} for {h}");
    assert!(v["contact_pairs"].as_u64().unwrap() > 0, "{v}");
    // auto searches on the CPU on a software adapter (lavapipe), on the GPU otherwise.
    let software = v["solver"].as_str().unwrap().contains("llvmpipe");
    let want = if software { "cpu" } else { "gpu" };
    assert_eq!(v["pair_search"], want, "{v}");
    // Asked for, the search runs in compute shaders, with the same guarantees.
    let out = origami()
        .arg("fold")
        .arg(&bird)
        .args(["--contact", "--solver", "gpu", "--pair-search", "gpu"])
        .args(["--steps", "3000", "--json"])
        .output()
        .unwrap();
    succeeded(&out);
    let v = json_of(&out.stdout);
    assert_eq!(v["pair_search"], "gpu", "{v}");
    assert_eq!(v["intersecting_pairs"], 0, "{v}");
}

#[test]
fn info_counts_the_crossing_layers_of_a_folded_fold_file() {
    let bird = shared("origami-simulator/Bases/birdBase.svg");
    let dir = tempfile::tempdir().unwrap();
    let mut counts = Vec::new();
    for (name, extra) in [("free.fold", &[][..]), ("contact.fold", &["--contact"][..])] {
        let out_path = dir.path().join(name);
        let out = origami()
            .arg("fold")
            .arg(&bird)
            .args(extra)
            .arg("--out")
            .arg(&out_path)
            .arg("--json")
            .output()
            .unwrap();
        succeeded(&out);
        let folded = json_of(&out.stdout)["intersecting_pairs"].as_u64().unwrap();
        let info = origami()
            .arg("info")
            .arg(&out_path)
            .arg("--json")
            .output()
            .unwrap();
        succeeded(&info);
        // The folded file, read back, has the crossings the fold reported.
        let read = json_of(&info.stdout)["intersecting_pairs"]
            .as_u64()
            .unwrap();
        assert_eq!(read, folded, "{name}");
        counts.push(read);
    }
    assert!(counts[0] > 0 && counts[1] == 0, "{counts:?}");
    // A flat pattern has none.
    let flat = origami()
        .arg("info")
        .arg(&bird)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(json_of(&flat.stdout)["intersecting_pairs"], 0);
}
