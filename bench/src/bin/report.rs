//! Reads criterion's results (`target/criterion`) and writes BENCHMARKS.md's generated
//! section (between `<!-- report:start -->` and `<!-- report:end -->`, keeping the hand-written
//! rest) and `docs/benchmarks.png`, a log–log plot of time per step against nodes like the
//! paper's Figure 9.
//!
//! Usage: `cargo run -p bench --bin report [-- --label "machine description"]
//! [--criterion DIR] [--section NAME]`: `--criterion` reads results from DIR instead of
//! `target/criterion` (e.g. those a device run brought back, see `bench/device/`), and
//! `--section NAME` writes between `<!-- report:NAME:start -->` and `<!-- report:NAME:end -->`
//! (appended when absent) instead of the default section, and the plot to
//! `docs/benchmarks-NAME.png`.

use plotters::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

struct Row {
    group: String,
    /// criterion's function id where the benchmark has one (e.g. `grid` in `grid/4225`).
    function: String,
    id: String,
    nodes: Option<u64>,
    mean_ns: f64,
    elements: Option<u64>,
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n == "new") && p.join("benchmark.json").exists() {
                out.push(p);
            } else {
                walk(&p, out);
            }
        }
    }
}

fn read_rows(root: &Path) -> Vec<Row> {
    let mut dirs = Vec::new();
    walk(root, &mut dirs);
    let mut rows = Vec::new();
    for d in dirs {
        let (Ok(b), Ok(e)) = (
            std::fs::read_to_string(d.join("benchmark.json")),
            std::fs::read_to_string(d.join("estimates.json")),
        ) else {
            continue;
        };
        let (Ok(b), Ok(e)) = (
            serde_json::from_str::<Value>(&b),
            serde_json::from_str::<Value>(&e),
        ) else {
            continue;
        };
        let group = b["group_id"].as_str().unwrap_or("").to_string();
        let id = b["value_str"]
            .as_str()
            .or(b["function_id"].as_str())
            .unwrap_or("")
            .to_string();
        let nodes = id.parse().ok();
        let function = b["function_id"].as_str().unwrap_or("").to_string();
        let elements = b["throughput"]["Elements"].as_u64();
        let mean_ns = e["mean"]["point_estimate"].as_f64().unwrap_or(f64::NAN);
        rows.push(Row {
            group,
            function,
            id,
            nodes,
            mean_ns,
            elements,
        });
    }
    rows.sort_by(|a, b| {
        (a.group.clone(), a.nodes, a.id.clone()).cmp(&(b.group.clone(), b.nodes, b.id.clone()))
    });
    rows
}

fn steps_per_iter(row: &Row) -> f64 {
    // gpu_step/K=k runs k steps per iteration; cpu_step, vs_origami_simulator and
    // input_order run 100.
    if ["cpu_step", "vs_origami_simulator", "input_order"]
        .iter()
        .any(|g| row.group.starts_with(g))
    {
        return 100.0;
    }
    row.group
        .split("K=")
        .nth(1)
        .and_then(|k| k.parse::<f64>().ok())
        .unwrap_or(1.0)
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let label = args
        .iter()
        .position(|a| a == "--label")
        .and_then(|i| args.get(i + 1).cloned())
        .unwrap_or_else(machine);
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let crit = arg("--criterion")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target/criterion"));
    let section = arg("--section");
    let rows = read_rows(&crit);
    if rows.is_empty() {
        eprintln!(
            "no criterion results under {}: run `cargo bench -p bench` first",
            crit.display()
        );
        std::process::exit(1);
    }
    let adapter =
        std::fs::read_to_string(crit.join("gpu-adapter.txt")).unwrap_or_else(|_| "none".into());
    let date = std::process::Command::new("date")
        .arg("-u")
        .arg("+%Y-%m-%d")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();

    let mut md = String::new();
    md.push_str(&format!(
        "Measured {date} on {label}; GPU adapter: {}.\n\n",
        adapter.trim()
    ));
    let vs: Vec<&Row> = rows
        .iter()
        .filter(|r| r.group.starts_with("vs_origami_simulator"))
        .collect();
    if !vs.is_empty() {
        // No ratio here: a ratio to Origami Simulator counts only when both sides ran in the
        // same run on the same machine (`versus.py`, its table above this section).
        md.push_str("### The app's mesh sizes (CPU solver, Miura-ori; side-by-side ratios: `versus.py`, above)\n\n| nodes | threads | steps / s |\n| ---: | ---: | ---: |\n");
        for r in vs {
            let Some(nodes) = r.nodes else { continue };
            let threads = r.group.split("threads=").nth(1).unwrap_or("?");
            let rate = 1e9 * steps_per_iter(r) / r.mean_ns;
            md.push_str(&format!("| {nodes} | {threads} | {rate:.0} |\n"));
        }
        md.push('\n');
    }
    let order: Vec<&Row> = rows
        .iter()
        .filter(|r| r.group.starts_with("input_order") && r.function == "grid")
        .collect();
    if !order.is_empty() {
        md.push_str("### Input order (CPU solver, Miura-ori listed in grid order and shuffled)\n\n| nodes | threads | grid steps / s | shuffled steps / s | shuffled ÷ grid |\n| ---: | ---: | ---: | ---: | ---: |\n");
        for g in order {
            let Some(s) = rows
                .iter()
                .find(|r| r.group == g.group && r.function == "shuffled" && r.id == g.id)
            else {
                continue;
            };
            let threads = g.group.split("threads=").nth(1).unwrap_or("?");
            let (rg, rs) = (1e11 / g.mean_ns, 1e11 / s.mean_ns);
            md.push_str(&format!(
                "| {} | {threads} | {rg:.0} | {rs:.0} | {:.2} |\n",
                g.id,
                rs / rg
            ));
        }
        md.push('\n');
    }
    md.push_str("### Time per step\n\n| solver | pattern | nodes | µs / step | steps / s | ns / node-step |\n| --- | --- | ---: | ---: | ---: | ---: |\n");
    let mut series: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| r.group.starts_with("cpu_step") || r.group.starts_with("gpu_step"))
    {
        let Some(nodes) = r.nodes else { continue };
        let per_step = r.mean_ns / steps_per_iter(r);
        let (solver, pattern) = match r.group.split('/').collect::<Vec<_>>().as_slice() {
            ["cpu_step", p, t] => (format!("CPU {t}"), p.to_string()),
            ["gpu_step", k] => (format!("GPU {k} steps/submission"), "miura".to_string()),
            _ => (r.group.clone(), String::new()),
        };
        md.push_str(&format!(
            "| {solver} | {pattern} | {nodes} | {:.2} | {:.0} | {:.2} |\n",
            per_step / 1e3,
            1e9 / per_step,
            per_step / nodes as f64
        ));
        let _ = r.elements;
        series
            .entry(format!("{solver} ({pattern})"))
            .or_default()
            .push((nodes as f64, per_step / 1e3));
    }
    let conv: Vec<&Row> = rows
        .iter()
        .filter(|r| r.group.starts_with("converge"))
        .collect();
    if !conv.is_empty() {
        md.push_str("\n### Time to converge from flat (CPU, one thread; exact 10×10 Miura-ori)\n\n| settings | steps | seconds |\n| --- | ---: | ---: |\n");
        for r in conv {
            let steps = std::fs::read_to_string(crit.join(format!("converge-{}.steps", r.id)))
                .unwrap_or_else(|_| "?".into());
            md.push_str(&format!(
                "| {} | {} | {:.3} |\n",
                r.id,
                steps.trim(),
                r.mean_ns / 1e9
            ));
        }
    }
    let mesh: Vec<&Row> = rows.iter().filter(|r| r.group == "mesh").collect();
    if !mesh.is_empty() {
        md.push_str("\n### Import + mesh (read SVG, clean up, trace faces, triangulate)\n\n| pattern | ms |\n| --- | ---: |\n");
        for r in mesh {
            md.push_str(&format!("| {} | {:.2} |\n", r.id, r.mean_ns / 1e6));
        }
    }
    let png = match &section {
        Some(name) => format!("docs/benchmarks-{name}.png"),
        None => "docs/benchmarks.png".to_string(),
    };
    md.push_str(&format!("\n![time per step against nodes]({png})\n"));

    let bm = root.join("BENCHMARKS.md");
    let old = std::fs::read_to_string(&bm).unwrap_or_default();
    let (start, end) = match &section {
        Some(name) => (
            format!("<!-- report:{name}:start -->"),
            format!("<!-- report:{name}:end -->"),
        ),
        None => (
            "<!-- report:start -->".to_string(),
            "<!-- report:end -->".to_string(),
        ),
    };
    let (start, end) = (start.as_str(), end.as_str());
    let new = match (old.find(start), old.find(end)) {
        (Some(a), Some(b)) if a < b => format!("{}{start}\n{md}{}", &old[..a], &old[b..]),
        _ => format!("{old}\n{start}\n{md}{end}\n"),
    };
    std::fs::write(&bm, new).expect("write BENCHMARKS.md");
    if let Err(e) = plot(&root.join(&png), &series) {
        eprintln!("plot: {e}");
    }
    println!("wrote {} and {png}", bm.display());
}

fn plot(
    path: &Path,
    series: &BTreeMap<String, Vec<(f64, f64)>>,
) -> Result<(), Box<dyn std::error::Error>> {
    std::fs::create_dir_all(path.parent().unwrap_or(Path::new(".")))?;
    plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::UBUNTU_LIGHT,
    )
    .map_err(|_| "font")?;
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let all: Vec<(f64, f64)> = series.values().flatten().copied().collect();
    let (x0, x1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (y0, y1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let mut chart = ChartBuilder::on(&root)
        .caption("time per step against nodes", ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (x0 * 0.7..x1 * 1.4).log_scale(),
            (y0 * 0.5..y1 * 2.0).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("nodes")
        .y_desc("µs per step")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(i).mix(1.0);
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    root.present()?;
    Ok(())
}
