//! `origami sweep`: many folds from one JSON manifest (inputs × a grid of `origami fold`
//! options), run N at a time on this machine or split into shards for a cluster scheduler's
//! array job, their results gathered into one table.
//!
//! * [`manifest`]: reading and checking the manifest (every entry and every combination is
//!   checked before any run), and the runs it lists, indexed from 0: input-major, then the
//!   grid's keys in the manifest's order, the last varying fastest.
//! * [`results`]: the result lines, `--resume`, `--merge` and the CSV table.
//!
//! A run is `origami fold` on one input with the manifest's `options` and the run's grid
//! values, done in this process on one CPU thread (`--threads 1` unless the manifest sets
//! `threads`), its outputs in `DIR/runs/NAME.ext` (NAME: the zero-padded index, the input's
//! stem and the grid values, e.g. `0003_miura_percent=50_fold-stiffness=0.7`), its line in
//! `DIR/results.jsonl` (or `results-K.jsonl` for shard K): the `fold --json` object with
//! `index`, `input` (relative to the manifest), `params` (the grid values), `exit` (the code
//! `fold` would exit with), `error` (null or the message), `outputs` (relative to DIR) and
//! `run_seconds` (the whole run: reading, meshing, solving, writing; `seconds` is the
//! solver's part). A failed run is a line with its error, never the end of the sweep. The
//! results are the same whatever the shard, the job count or the order (the CPU solver gives
//! the same bits on any number of threads and kernels); only `seconds`, `steps_per_second`,
//! `run_seconds` and `kernels` (the CPU's vector code, which differs between hosts) differ
//! ([`results::TIMINGS`]).

pub mod manifest;
pub mod results;

use crate::app::{AppError, Exit};
use crate::cli::{self, Cli, Command, Console};
use crate::export::ExportOptions;
use clap::Parser;
use manifest::{Manifest, Output, RunSpec};
use serde_json::{json, Value};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// What `origami sweep` was asked to do.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// Runs at a time (default: the machine's cores).
    pub jobs: usize,
    /// Only the runs with index ≡ K (mod N).
    pub shard: Option<(usize, usize)>,
    /// Skip runs already done (their result line, and their outputs unless the run failed).
    pub resume: bool,
}

/// The cores this process may use: `--jobs`'s default.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Parses `K/N` (0 ≤ K < N).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("{s:?} is not K/N (e.g. 0/4: the first of four shards)"))?;
    let k: usize = k.trim().parse().map_err(|_| format!("bad K in {s:?}"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("bad N in {s:?}"))?;
    if n == 0 || k >= n {
        return Err(format!("{s:?}: need 0 <= K < N"));
    }
    Ok((k, n))
}

/// Runs the sweep of `manifest` into `dir`; a summary on stderr. Failed runs are results,
/// not errors: this fails only when the sweep itself cannot go on (a bad manifest, a folder
/// it cannot write).
pub fn sweep(manifest_path: &Path, dir: &Path, o: &SweepOptions) -> Result<(), AppError> {
    let m = Manifest::read(manifest_path)?;
    std::fs::create_dir_all(dir.join("runs")).map_err(|e| {
        AppError::input(format!(
            "{}: cannot create: {e}",
            dir.join("runs").display()
        ))
    })?;
    record(dir, &m)?;
    let results = dir.join(results::file_name(o.shard));
    let mine: Vec<usize> = (0..m.runs())
        .filter(|i| o.shard.is_none_or(|(k, n)| i % n == k))
        .collect();
    let mut kept = Vec::new();
    let mut kept_index = std::collections::HashSet::new();
    if results.exists() {
        if !o.resume {
            return Err(AppError::new(
                Exit::Usage,
                format!(
                    "{} exists: add --resume to go on with that sweep, or choose another --out",
                    results.display()
                ),
            ));
        }
        let (lines, warnings) = results::read_lines(&results)?;
        for w in warnings {
            eprintln!("origami: warning: {w}");
        }
        for l in lines {
            let Some(i) = results::index_of(&l) else {
                continue;
            };
            if mine.binary_search(&i).is_ok() && done(dir, &l) && kept_index.insert(i) {
                kept.push(l);
            }
        }
        // Keep the finished runs' lines only: the others run again and append theirs.
        results::write_sorted(&results, &mut kept)?;
    }
    let todo: Vec<RunSpec> = mine
        .iter()
        .filter(|i| !kept_index.contains(*i))
        .map(|&i| m.run(i))
        .collect();
    if o.resume && !kept.is_empty() {
        eprintln!(
            "origami: sweep: {} of {} runs already done, {} to run",
            kept.len(),
            mine.len(),
            todo.len()
        );
    }
    let mut out = results::Appender::open(&results)?;
    let bar = progress_bar(todo.len());
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<Value>();
    let mut write_error = None;
    std::thread::scope(|s| {
        for _ in 0..o.jobs.clamp(1, todo.len().max(1)) {
            let tx = tx.clone();
            let (m, todo, next) = (&m, &todo, &next);
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(spec) = todo.get(i) else { break };
                if tx.send(run_one(m, dir, spec)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        for line in rx {
            if write_error.is_none() {
                if let Err(e) = out.push(&line) {
                    // Stop handing out runs; the workers finish the ones they hold.
                    next.store(todo.len(), Ordering::Relaxed);
                    write_error = Some(e);
                }
            }
            if let Some(b) = &bar {
                b.inc(1);
            }
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(e) = write_error {
        return Err(e);
    }
    let (mut lines, _) = results::read_lines(&results)?;
    results::write_sorted(&results, &mut lines)?;
    if o.shard.is_none() {
        let keys: Vec<String> = m.grid.iter().map(|(k, _)| k.clone()).collect();
        results::write_atomic(&dir.join("results.csv"), &results::csv(&lines, &keys))?;
    }
    summary(&lines, mine.len(), &results);
    Ok(())
}

/// `origami sweep MANIFEST --dry-run`: checks the manifest as a sweep would and prints each
/// run as one JSON line (`index`, `input`, `params`, `name`), then the count on stderr.
pub fn dry_run(manifest_path: &Path) -> Result<(), AppError> {
    use std::io::Write;
    let m = Manifest::read(manifest_path)?;
    let mut out = std::io::stdout().lock();
    for i in 0..m.runs() {
        let spec = m.run(i);
        let line = json!({
            "index": spec.index,
            "input": m.inputs[spec.input].name,
            "params": spec.params,
            "name": spec.name,
        });
        // A closed pipe (`| head`) ends the listing, not the process with a panic.
        if writeln!(out, "{line}").is_err() {
            return Ok(());
        }
    }
    eprintln!(
        "origami: sweep: {} runs ({} inputs × {} grid points): none run (--dry-run)",
        m.runs(),
        m.inputs.len(),
        m.runs() / m.inputs.len().max(1)
    );
    Ok(())
}

/// Writes `DIR/sweep.json` (what the sweep is: its runs, inputs, grid, options, outputs), or
/// checks that the one there is the same: two different sweeps never share a folder.
fn record(dir: &Path, m: &Manifest) -> Result<(), AppError> {
    let path = dir.join("sweep.json");
    let rec = m.record();
    if let Ok(text) = std::fs::read_to_string(&path) {
        match serde_json::from_str::<Value>(&text) {
            Ok(old) if old == rec => return Ok(()),
            _ => {
                return Err(AppError::input(format!(
                    "{} describes another sweep than {}: use another --out",
                    path.display(),
                    m.path.display()
                )))
            }
        }
    }
    results::write_atomic(&path, &format!("{rec:#}\n"))
}

/// A result line that needs no rerun: a failure (it would fail again), or a success whose
/// outputs all exist.
fn done(dir: &Path, line: &Value) -> bool {
    if !line.get("error").is_none_or(Value::is_null) {
        return true;
    }
    let Some(outs) = line.get("outputs").and_then(Value::as_array) else {
        return false;
    };
    outs.iter()
        .all(|o| o.as_str().is_some_and(|p| dir.join(p).is_file()))
}

/// Runs one fold in this process and makes its result line (never panics out: a panic in
/// the run is its error, exit 101).
fn run_one(m: &Manifest, dir: &Path, spec: &RunSpec) -> Value {
    let t0 = std::time::Instant::now();
    let input = &m.inputs[spec.input];
    let rel: Vec<String> = m
        .outputs
        .iter()
        .map(|o| format!("runs/{}{}", spec.name, o.suffix()))
        .collect();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        fold_run(m, dir, spec, &rel)
    }))
    .unwrap_or_else(|_| {
        Err(AppError::new(
            Exit::Internal,
            format!("{}: internal error (a panic; please report it)", input.name),
        ))
    });
    let mut line = json!({
        "index": spec.index,
        "input": input.name,
        "params": spec.params,
    });
    match outcome {
        Ok(v) => {
            line["exit"] = json!(Exit::Ok.code());
            line["error"] = Value::Null;
            line["outputs"] = json!(rel);
            line["run_seconds"] = json!(t0.elapsed().as_secs_f64());
            if let (Some(l), Value::Object(f)) = (line.as_object_mut(), v) {
                for (k, x) in f {
                    l.entry(k).or_insert(x);
                }
            }
            // The name the results know the input by (not the path this host opened).
            line["file"] = json!(input.name);
        }
        Err(e) => {
            line["exit"] = json!(e.code.code());
            line["error"] = json!(e.message);
            line["outputs"] = json!([]);
            line["run_seconds"] = json!(t0.elapsed().as_secs_f64());
        }
    }
    line
}

/// `origami fold` with the run's options, parsed exactly as the command line would be.
fn fold_run(m: &Manifest, dir: &Path, spec: &RunSpec, rel: &[String]) -> Result<Value, AppError> {
    let mut argv: Vec<std::ffi::OsString> = vec!["origami".into(), "fold".into()];
    argv.push(m.inputs[spec.input].path.clone().into_os_string());
    argv.extend(m.args(spec)?.into_iter().map(Into::into));
    let mut files: Vec<PathBuf> = Vec::new();
    for (o, r) in m.outputs.iter().zip(rel) {
        let p = dir.join(r);
        match o {
            Output::File(_) => files.push(p),
            Output::Curve => argv.extend(["--curve".into(), p.into_os_string()]),
        }
    }
    let cli = Cli::try_parse_from(argv).map_err(|e| {
        AppError::new(
            Exit::Usage,
            e.to_string().lines().next().unwrap_or("").to_string(),
        )
    })?;
    let Command::Fold {
        input,
        fold,
        facets_as_join,
        stl_double_sided,
        ..
    } = cli.command
    else {
        return Err(AppError::new(Exit::Internal, "a sweep run is not a fold"));
    };
    let options = ExportOptions {
        facets_as_join,
        stl_double_sided,
        ..ExportOptions::DEFAULT
    };
    cli::fold(input.as_deref(), &fold, &files, &options, Console::Quiet)
}

fn progress_bar(n: usize) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() || n == 0 {
        return None;
    }
    let b = indicatif::ProgressBar::new(n as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} runs {per_sec} [{elapsed_precise}, {eta} left]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(b)
}

/// One line on stderr: how many runs, how many failed and which.
fn summary(lines: &[Value], expected: usize, path: &Path) {
    let failed: Vec<String> = lines
        .iter()
        .filter(|l| !l.get("error").is_none_or(Value::is_null))
        .filter_map(|l| results::index_of(l).map(|i| i.to_string()))
        .collect();
    let mut s = format!(
        "origami: sweep: {} of {expected} runs in {}",
        lines.len(),
        path.display()
    );
    if !failed.is_empty() {
        s.push_str(&format!(
            "; {} failed (runs {}: see their \"error\")",
            failed.len(),
            list(&failed)
        ));
    }
    eprintln!("{s}");
}

/// At most 20 items, then a count.
fn list(items: &[String]) -> String {
    if items.len() <= 20 {
        items.join(", ")
    } else {
        format!("{}, … ({} more)", items[..20].join(", "), items.len() - 20)
    }
}

/// `origami sweep --merge DIR`: joins `DIR/results-*.jsonl` into `DIR/results.jsonl` (sorted
/// by index) and `DIR/results.csv`; missing runs are an error (exit 1) that lists them,
/// failed runs a warning.
pub fn merge(dir: &Path) -> Result<(), AppError> {
    let rec_path = dir.join("sweep.json");
    let rec: Value = std::fs::read_to_string(&rec_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            AppError::input(format!(
                "{}: missing or unreadable: is {} a sweep's --out folder?",
                rec_path.display(),
                dir.display()
            ))
        })?;
    let total = rec["runs"].as_u64().unwrap_or(0) as usize;
    let keys: Vec<String> = rec["grid"]
        .as_object()
        .map(|g| g.keys().cloned().collect())
        .unwrap_or_default();
    let mut shards: Vec<(usize, PathBuf)> = std::fs::read_dir(dir)
        .map_err(|e| AppError::input(format!("{}: cannot read: {e}", dir.display())))?
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let k = name.strip_prefix("results-")?.strip_suffix(".jsonl")?;
            Some((k.parse().ok()?, e.path()))
        })
        .collect();
    shards.sort();
    if shards.is_empty() {
        return Err(AppError::input(format!(
            "{}: no results-K.jsonl to merge (the shards write them: origami sweep --shard K/N)",
            dir.display()
        )));
    }
    let mut by_index = std::collections::BTreeMap::new();
    for (_, p) in &shards {
        let (ls, warnings) = results::read_lines(p)?;
        for w in warnings {
            eprintln!("origami: warning: {w}");
        }
        for l in ls {
            let i = results::index_of(&l).unwrap_or(usize::MAX);
            if i >= total {
                eprintln!(
                    "origami: warning: {}: run {i} is not in this sweep of {total} runs: ignored",
                    p.display()
                );
            } else if let std::collections::btree_map::Entry::Vacant(e) = by_index.entry(i) {
                e.insert(l);
            } else {
                eprintln!(
                    "origami: warning: {}: run {i} is in another shard's file too: the first kept",
                    p.display()
                );
            }
        }
    }
    let missing: Vec<String> = (0..total)
        .filter(|i| !by_index.contains_key(i))
        .map(|i| i.to_string())
        .collect();
    let mut lines: Vec<Value> = by_index.into_values().collect();
    let out = dir.join("results.jsonl");
    results::write_sorted(&out, &mut lines)?;
    results::write_atomic(&dir.join("results.csv"), &results::csv(&lines, &keys))?;
    summary(&lines, total, &out);
    if !missing.is_empty() {
        return Err(AppError::input(format!(
            "{}: {} of {total} runs have no result: {} (run their shards again with --resume)",
            dir.display(),
            missing.len(),
            list(&missing)
        )));
    }
    Ok(())
}
