//! `origami animate` through the library's command line (the same parse and code path as the
//! binary): multi-frame FOLD read back by fold-io and set against the Miura-ori's exact rigid
//! foldings, fold stages, the GIF decoded, the glTF binary's morph targets against the FOLD
//! frames, and the errors.

use bench::patterns::{miura, rms_after_alignment};
use clap::Parser;
use fold_io::{count_frames, read_fold, write_fold, FoldReadOptions, FoldWriteOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Runs `origami animate ARGS`.
fn animate(args: &[&str]) -> Result<(), viewer::app::AppError> {
    let argv = ["origami", "animate"].iter().chain(args);
    let cli = viewer::cli::Cli::try_parse_from(argv).expect("arguments parse");
    viewer::cli::run(cli)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Frame `k` of a FOLD text (0: the top level).
fn frame(text: &str, k: usize) -> fold_io::CreasePattern {
    read_fold(text, "anim.fold", &FoldReadOptions::DEFAULT.with_frame(k))
        .unwrap_or_else(|e| panic!("frame {k}: {e}"))
}

fn size_of(points: &[[f64; 3]]) -> f64 {
    let (lo, hi) = fold_io::bounding_box(points).unwrap();
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
}

#[test]
fn every_frame_of_an_animated_miura_is_one_of_its_rigid_foldings() {
    // 4×4 Miura-ori, sector angle 60°, folded to facet tilt γ = 45° at 100 %.
    let (a, b, alpha, gamma) = (1.0, 1.0, 60f64.to_radians(), 45f64.to_radians());
    let m = miura(4, 4, a, b, alpha, gamma);
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("miura.fold");
    std::fs::write(&input, write_fold(&m.pattern, &FoldWriteOptions::DEFAULT)).unwrap();
    let out = dir.path().join("anim.fold");
    animate(&[
        s(&input),
        "--frames",
        "5",
        "--solver",
        "cpu",
        "--out",
        s(&out),
    ])
    .unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let root: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        count_frames(&root),
        1 + 5,
        "the crease pattern and five frames"
    );
    let cp = frame(&text, 0);
    assert_eq!(cp.frame_classes, vec!["creasePattern".to_string()]);
    let n = m.pattern.vertices.len();
    // The input's vertices first, in order, as `origami fold --out X.fold` writes them.
    for (p, q) in cp.vertices.iter().zip(&m.pattern.vertices) {
        assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
    }
    // The Miura-ori folds rigidly along a one-parameter family (γ from 0 to 90°). The
    // model's targets scale every crease linearly with the fold percent, which matches the
    // family only at 0 and 100 % (tan(ρ/2) = cos α tan γ is not linear), so at the frames
    // between, the physics settles on a compromise. Each frame must still be within the
    // tolerance of the exact-shape test (0.5 % of the size, `miura_folds_to_its_exact_shape`)
    // of the family member nearest to it, that member's γ must grow frame by frame, and
    // the first and last frames must be the flat sheet and γ = 45°.
    let mut last_gamma = -1.0;
    for k in 1..=5 {
        let f = frame(&text, k);
        assert_eq!(
            f.vertices.len(),
            cp.vertices.len(),
            "frame {k} inherits the topology"
        );
        assert_eq!(f.edges.len(), cp.edges.len());
        let got = &f.vertices[..n];
        let rms_at = |g: f64| rms_after_alignment(got, &miura(4, 4, a, b, alpha, g).folded);
        // Golden-section search for the nearest γ in [0, 60°].
        let (mut lo, mut hi) = (0.0f64, 60f64.to_radians());
        let r = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..60 {
            let (x1, x2) = (hi - r * (hi - lo), lo + r * (hi - lo));
            if rms_at(x1) < rms_at(x2) {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        let g = (lo + hi) / 2.0;
        let size = size_of(&m.folded);
        let rms = rms_at(g);
        eprintln!(
            "frame {k}: nearest rigid folding γ = {:.2}°, RMS {:.2e} of the size",
            g.to_degrees(),
            rms / size
        );
        assert!(rms < 0.005 * size, "frame {k}: RMS {rms} off the family");
        assert!(g > last_gamma, "frame {k}: γ {g} did not grow");
        last_gamma = g;
        if k == 1 {
            assert!(g.to_degrees() < 0.5, "the first frame (0 %) is flat: γ {g}");
        }
        if k == 5 {
            assert!(
                (g - gamma).abs().to_degrees() < 1.0,
                "the last frame: γ {g}"
            );
        }
    }
}

/// A 2 × 2 sheet: first folded in half along y = 1 (stage 1), then the two layers in half
/// along x = 1 (stage 2: valley above the first crease, mountain below, where the sheet lies
/// flipped), all to 170°.
const TWO_STAGES: &str = r#"{"vertices_coords": [[0,0],[1,0],[2,0],[0,1],[1,1],[2,1],[0,2],[1,2],[2,2]],
 "edges_vertices": [[0,1],[1,2],[2,5],[5,8],[8,7],[7,6],[6,3],[3,0],[3,4],[4,5],[1,4],[4,7]],
 "edges_assignment": ["B","B","B","B","B","B","B","B","V","V","M","V"],
 "edges_foldAngle": [0,0,0,0,0,0,0,0,170,170,-170,170],
 "origami:edges_foldStage": [null,null,null,null,null,null,null,null,1,1,2,2]}"#;

/// Fold angles (degrees) of the four creases in frame `k`.
fn crease_angles(text: &str, k: usize) -> Vec<f64> {
    frame(text, k).edges[8..12]
        .iter()
        .map(|e| e.fold_angle.unwrap())
        .collect()
}

#[test]
fn a_two_stage_fold_follows_its_stages_and_ends_where_the_angles_say() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("two.fold");
    std::fs::write(&input, TWO_STAGES).unwrap();
    let (staged, once) = (dir.path().join("staged.fold"), dir.path().join("once.fold"));
    let common = ["--frames", "5", "--solver", "cpu", "--out"];
    let mut args = vec![s(&input), "--stages"];
    args.extend(common);
    args.push(s(&staged));
    animate(&args).unwrap();
    let mut args = vec![s(&input)];
    args.extend(common);
    args.push(s(&once));
    animate(&args).unwrap();
    let (st, on) = (
        std::fs::read_to_string(&staged).unwrap(),
        std::fs::read_to_string(&once).unwrap(),
    );
    // Five frames at stage positions 0, 0.5, 1, 1.5, 2: at the end of stage 1 (frame 3) the
    // first crease is folded (near its 170°: the flattened pair settles a little past it)
    // and the second still flat, while folding both at once has all four part way (the
    // first line ahead: at this vertex the two lines cannot fold rigidly together, and the
    // facets bend).
    let mid = crease_angles(&st, 3);
    assert!(mid[0] > 160.0 && mid[1] > 160.0, "stage 1 done: {mid:?}");
    assert!(
        mid[2].abs() < 5.0 && mid[3].abs() < 5.0,
        "stage 2 not begun: {mid:?}"
    );
    let half = crease_angles(&on, 3);
    for a in &half {
        assert!(
            (20.0..160.0).contains(&a.abs()),
            "at 50 % all fold together: {half:?}"
        );
    }
    // What differs is the path. The ends agree: without contact (no layer stops another),
    // the folded state is fixed by the fold angles, whatever the order that reached them;
    // the layer order that real paper gets from the sequence needs self-contact.
    let (a, b) = (crease_angles(&st, 5), crease_angles(&on, 5));
    for (x, y) in a.iter().zip(&b) {
        assert!(
            x.abs() > 160.0 && (x - y).abs() < 1.0,
            "ends {a:?} vs {b:?}"
        );
    }
    let (pa, pb) = (frame(&st, 5).vertices, frame(&on, 5).vertices);
    let rms = rms_after_alignment(&pa, &pb);
    assert!(
        rms < 0.02 * size_of(&frame(&st, 0).vertices),
        "end RMS {rms}"
    );
}

/// Pixels of Origami Simulator's front colour (#ec008b, shaded).
fn is_front(px: &[u8]) -> bool {
    px[0] > 100 && px[1] < 60 && px[2] > 40 && px[0] > px[2]
}

/// The share of the front-coloured pixels within 12 levels of the commonest front colour:
/// near 1 for a flat sheet (one normal, one shade), well below for a folded one.
fn one_shade_share(rgba: &[u8]) -> f64 {
    let front: Vec<&[u8]> = rgba.chunks(4).filter(|p| is_front(p)).collect();
    let mut counts = std::collections::HashMap::new();
    for p in &front {
        *counts.entry((p[0], p[1], p[2])).or_insert(0usize) += 1;
    }
    let Some((&(r, g, b), _)) = counts.iter().max_by_key(|(_, n)| **n) else {
        return 0.0;
    };
    let near = front
        .iter()
        .filter(|p| {
            (p[0] as i32 - r as i32).abs() <= 12
                && (p[1] as i32 - g as i32).abs() <= 12
                && (p[2] as i32 - b as i32).abs() <= 12
        })
        .count();
    near as f64 / front.len() as f64
}

fn gpu_required() -> bool {
    std::env::var("ORIGAMI_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

#[test]
fn the_gif_has_every_frame_flat_first_and_folded_last() {
    let dir = tempfile::tempdir().unwrap();
    let gif_path = dir.path().join("a.gif");
    let r = animate(&[
        "--frames",
        "6",
        "--size",
        "96x64",
        "--solver",
        "cpu",
        "--out",
        s(&gif_path),
    ]);
    if let Err(e) = r {
        assert!(!gpu_required(), "{}", e.message);
        eprintln!("skipped (no adapter to render with): {}", e.message);
        return;
    }
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    assert_eq!((d.width(), d.height()), (96, 64));
    let mut frames = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (96, 64), "every frame the whole image");
        frames.push(f.buffer.to_vec());
    }
    assert_eq!(frames.len(), 6);
    for (k, f) in frames.iter().enumerate() {
        let front = f.chunks(4).filter(|p| is_front(p)).count();
        assert!(
            front > 96 * 64 / 50,
            "frame {k}: the model's colour is missing"
        );
    }
    let (first, last) = (one_shade_share(&frames[0]), one_shade_share(&frames[5]));
    eprintln!("one-shade share: first {first:.2}, last {last:.2}");
    assert!(first > 0.9, "the first frame is the flat sheet: {first}");
    assert!(
        last < 0.7,
        "the last frame is folded (many facet shades): {last}"
    );
}

/// The GLB's JSON and binary chunks.
fn glb_chunks(bytes: &[u8]) -> (Value, Vec<u8>) {
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32_at(4), 2, "glTF 2");
    assert_eq!(u32_at(8), bytes.len(), "the header's length");
    let jl = u32_at(12);
    assert_eq!(&bytes[16..20], b"JSON");
    let json: Value = serde_json::from_slice(&bytes[20..20 + jl]).unwrap();
    let b0 = 20 + jl;
    let bl = u32_at(b0);
    assert_eq!(&bytes[b0 + 4..b0 + 8], b"BIN\0");
    (json, bytes[b0 + 8..b0 + 8 + bl].to_vec())
}

/// Accessor `i`'s floats.
fn floats(json: &Value, bin: &[u8], i: usize) -> Vec<f32> {
    let a = &json["accessors"][i];
    let v = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let off = v["byteOffset"].as_u64().unwrap_or(0) as usize;
    let len = v["byteLength"].as_u64().unwrap() as usize;
    bin[off..off + len]
        .chunks(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[test]
fn the_glb_has_a_morph_target_per_frame_and_ends_in_the_final_state() {
    let dir = tempfile::tempdir().unwrap();
    let (glb, fold): (PathBuf, PathBuf) = (dir.path().join("a.glb"), dir.path().join("a.fold"));
    animate(&[
        "--frames",
        "7",
        "--solver",
        "cpu",
        "--out",
        s(&glb),
        "--out",
        s(&fold),
    ])
    .unwrap();
    let (json, bin) = glb_chunks(&std::fs::read(&glb).unwrap());
    let prims = json["meshes"][0]["primitives"].as_array().unwrap();
    assert_eq!(prims.len(), 2, "front and back");
    for p in prims {
        assert_eq!(
            p["targets"].as_array().unwrap().len(),
            7,
            "one morph target a frame"
        );
    }
    assert_eq!(json["meshes"][0]["weights"].as_array().unwrap().len(), 7);
    let sampler = &json["animations"][0]["samplers"][0];
    let times = floats(&json, &bin, sampler["input"].as_u64().unwrap() as usize);
    assert_eq!(times.len(), 7);
    assert!(times.windows(2).all(|w| w[1] > w[0]));
    // Base positions + the last frame's target = the final state (the FOLD's last frame).
    let base = floats(
        &json,
        &bin,
        prims[0]["attributes"]["POSITION"].as_u64().unwrap() as usize,
    );
    let t6 = floats(
        &json,
        &bin,
        prims[0]["targets"][6]["POSITION"].as_u64().unwrap() as usize,
    );
    let text = std::fs::read_to_string(&fold).unwrap();
    let last = frame(&text, 7).vertices;
    let size = size_of(&last);
    assert_eq!(base.len(), 3 * last.len());
    for (i, p) in last.iter().enumerate() {
        for c in 0..3 {
            let got = (base[3 * i + c] + t6[3 * i + c]) as f64;
            // f32 storage of input-unit coordinates: a few ulp of the size.
            assert!(
                (got - p[c]).abs() < 1e-5 * size,
                "vertex {i}: {got} vs {}",
                p[c]
            );
        }
    }
    // And frame 0's target is zero: the base is the first frame.
    let t0 = floats(
        &json,
        &bin,
        prims[0]["targets"][0]["POSITION"].as_u64().unwrap() as usize,
    );
    assert!(t0.iter().all(|d| *d == 0.0));
}

#[test]
fn animate_refuses_what_it_cannot_do_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.fold");
    let e = animate(&["--stages", "--out", s(&out)]).unwrap_err();
    assert!(
        e.message.contains("no crease has a fold stage"),
        "{}",
        e.message
    );
    let e = animate(&["--out", s(&dir.path().join("a.mp4"))]).unwrap_err();
    assert!(e.message.contains("no video encoder"), "{}", e.message);
    let e = animate(&["--frames", "0", "--out", s(&out)]).unwrap_err();
    assert!(e.message.contains("--frames 0"), "{}", e.message);
    let e = animate(&["--steps", "10", "--out", s(&out)]).unwrap_err();
    assert!(e.message.contains("--steps-per-frame"), "{}", e.message);
    assert!(!out.exists(), "nothing written");
}

/// The same two stages as frames of a FOLD file: frame 1 folds the first line, frame 2 both.
fn two_stage_frames(second: &str) -> String {
    let base = TWO_STAGES.replace(
        ",\n \"origami:edges_foldStage\": [null,null,null,null,null,null,null,null,1,1,2,2]",
        "",
    );
    let frames = format!(
        r#", "file_frames": [
          {{"frame_inherit": true, "frame_parent": 0, "edges_foldAngle": [0,0,0,0,0,0,0,0,170,170,0,0]}},
          {{"frame_inherit": true, "frame_parent": 0, {second}}}]}}"#
    );
    let trimmed = base.trim_end().strip_suffix('}').unwrap().to_string();
    trimmed + &frames
}

#[test]
fn fold_frames_are_stages_too_and_a_frame_of_another_topology_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let by_field = dir.path().join("field.fold");
    let by_frames = dir.path().join("frames.fold");
    std::fs::write(&by_field, TWO_STAGES).unwrap();
    std::fs::write(
        &by_frames,
        two_stage_frames(r#""edges_foldAngle": [0,0,0,0,0,0,0,0,170,170,-170,170]"#),
    )
    .unwrap();
    let (a, b) = (dir.path().join("a.fold"), dir.path().join("b.fold"));
    for (input, out) in [(&by_field, &a), (&by_frames, &b)] {
        animate(&[
            s(input),
            "--stages",
            "--frames",
            "5",
            "--solver",
            "cpu",
            "--out",
            s(out),
        ])
        .unwrap();
    }
    // Stage positions 0, 0.5, 1, 1.5, 2 give the same targets both ways, to the bit (the
    // fractions are 0, ½ and 1), so the recorded frames are the same numbers.
    let (ta, tb) = (
        std::fs::read_to_string(&a).unwrap(),
        std::fs::read_to_string(&b).unwrap(),
    );
    for k in 1..=5 {
        assert_eq!(frame(&ta, k).vertices, frame(&tb, k).vertices, "frame {k}");
    }
    // A frame that rewires an edge is refused, naming the file, the frame and the edge.
    let bad = dir.path().join("bad.fold");
    std::fs::write(
        &bad,
        two_stage_frames(r#""edges_vertices": [[0,1],[1,2],[2,5],[5,7],[8,7],[7,6],[6,3],[3,0],[3,4],[4,5],[1,4],[4,7]]"#),
    )
    .unwrap();
    let e = animate(&[s(&bad), "--stages", "--out", s(&dir.path().join("c.fold"))]).unwrap_err();
    assert!(
        e.message
            .contains("bad.fold: file_frames[1]: edges_vertices[3] is [5, 7], in frame 0 [5, 8]"),
        "{}",
        e.message
    );
}

/// A pattern given as text (the web page's drop, picker and `origamiLoad`) is the file's
/// pattern: the same mesh, and a multi-frame FOLD's frames are its stages as from the file;
/// an SVG text is told by its name, or by its first character without one.
#[test]
fn a_pattern_loaded_as_text_is_the_files_pattern_and_its_frames_are_stages() {
    use viewer::app::{load, load_text};
    use viewer::stages::Stages;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frames.fold");
    let text = two_stage_frames(r#""edges_foldAngle": [0,0,0,0,0,0,0,0,170,170,-170,170]"#);
    std::fs::write(&path, &text).unwrap();
    let from_file = load(Some(&path), 0).unwrap();
    let from_text = load_text(&text, "frames.fold", crease_mesh::Triangulation::Delaunay).unwrap();
    assert_eq!(from_text.mesh.vertices, from_file.mesh.vertices);
    assert_eq!(from_text.mesh.triangles, from_file.mesh.triangles);
    let stages = |l: &viewer::app::Loaded| Stages::of(l, &l.model().unwrap()).unwrap();
    let (a, b) = (stages(&from_file), stages(&from_text));
    assert!(matches!(a, Stages::Frames(ref f) if f.len() == 2), "{a:?}");
    assert_eq!(a, b);
    // An SVG, by name and without one.
    let svg =
        std::fs::read_to_string(tests::patterns().join("origami-simulator/Bases/birdBase.svg"))
            .unwrap();
    let by_file = load(
        Some(&tests::patterns().join("origami-simulator/Bases/birdBase.svg")),
        0,
    )
    .unwrap();
    for name in ["birdBase.svg", "pasted"] {
        let l = load_text(&svg, name, crease_mesh::Triangulation::Delaunay).unwrap();
        assert_eq!(l.mesh.triangles, by_file.mesh.triangles, "{name}");
    }
    // A bad text's error names it.
    let Err(e) = load_text(
        "{ nope",
        "broken.fold",
        crease_mesh::Triangulation::Delaunay,
    ) else {
        panic!("a bad FOLD text was read");
    };
    assert!(e.message.starts_with("broken.fold"), "{}", e.message);
}
