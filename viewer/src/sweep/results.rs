//! A sweep's results: one JSON line per run, read back for `--resume` and `--merge`, and
//! written out sorted by run index with a CSV table beside them.

use crate::app::AppError;
use serde_json::{Map, Value};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The fields that differ between two runs of the same sweep: the timings, and the CPU
/// kernels (which differ between the hosts of a cluster; every set gives the same bits).
pub const TIMINGS: [&str; 4] = ["seconds", "steps_per_second", "run_seconds", "kernels"];

/// `DIR/results.jsonl` for a whole sweep, `DIR/results-K.jsonl` for shard K.
pub fn file_name(shard: Option<(usize, usize)>) -> String {
    match shard {
        None => "results.jsonl".into(),
        Some((k, _)) => format!("results-{k}.jsonl"),
    }
}

/// The run index of a result line.
pub fn index_of(line: &Value) -> Option<usize> {
    line.get("index")?.as_u64().map(|i| i as usize)
}

/// The lines of a results file that parse and carry an index, and a warning for each that
/// does not (a run cut off mid-write by a preempted job leaves a partial last line).
pub fn read_lines(path: &Path) -> Result<(Vec<Value>, Vec<String>), AppError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| AppError::input(format!("{}: cannot read: {e}", path.display())))?;
    let mut lines = Vec::new();
    let mut warnings = Vec::new();
    for (n, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<Value>(l) {
            Ok(v) if index_of(&v).is_some() => lines.push(v),
            _ => warnings.push(format!(
                "{}:{}: not a result line (cut off?): ignored",
                path.display(),
                n + 1
            )),
        }
    }
    Ok((lines, warnings))
}

/// Writes `text` to `path` through a temporary file beside it, so a reader never sees half.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), AppError> {
    let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
    let fail =
        |e: std::io::Error| AppError::input(format!("{}: cannot write: {e}", path.display()));
    std::fs::write(&tmp, text).map_err(fail)?;
    std::fs::rename(&tmp, path).map_err(fail)
}

/// Sorts `lines` by run index and writes them to `path`, one JSON object a line.
pub fn write_sorted(path: &Path, lines: &mut [Value]) -> Result<(), AppError> {
    lines.sort_by_key(|l| index_of(l).unwrap_or(usize::MAX));
    let mut text = String::new();
    for l in lines.iter() {
        text.push_str(&l.to_string());
        text.push('\n');
    }
    write_atomic(path, &text)
}

/// Appends result lines as runs finish (flushed line by line: a preempted job keeps every
/// finished run).
pub struct Appender {
    file: std::fs::File,
    path: PathBuf,
}

impl Appender {
    /// Opens `path` to append, creating it.
    pub fn open(path: &Path) -> Result<Appender, AppError> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| AppError::input(format!("{}: cannot write: {e}", path.display())))?;
        Ok(Appender {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Appends one line.
    pub fn push(&mut self, line: &Value) -> Result<(), AppError> {
        writeln!(self.file, "{line}")
            .and_then(|_| self.file.flush())
            .map_err(|e| AppError::input(format!("{}: cannot write: {e}", self.path.display())))
    }
}

/// One CSV field, quoted where it must be.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A JSON value as CSV text: strings bare, lists joined with `; `, null empty.
fn csv_text(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(csv_text).collect::<Vec<_>>().join("; "),
        other => other.to_string(),
    }
}

/// The table of `lines` (sorted by index): `index`, `input`, one `param.KEY` column per grid
/// key, `exit`, `error`, `outputs`, then every other field in the order they first appear.
pub fn csv(lines: &[Value], grid_keys: &[String]) -> String {
    let fixed = ["index", "input", "params", "exit", "error", "outputs"];
    let mut rest: Vec<String> = Vec::new();
    for l in lines {
        for k in l.as_object().into_iter().flat_map(Map::keys) {
            if !fixed.contains(&k.as_str()) && !rest.contains(k) {
                rest.push(k.clone());
            }
        }
    }
    let mut header: Vec<String> = vec!["index".into(), "input".into()];
    header.extend(grid_keys.iter().map(|k| format!("param.{k}")));
    header.extend(["exit", "error", "outputs"].map(String::from));
    header.extend(rest.iter().cloned());
    let mut out = header
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for l in lines {
        let get = |k: &str| l.get(k).map(csv_text).unwrap_or_default();
        let mut row = vec![get("index"), get("input")];
        row.extend(grid_keys.iter().map(|k| {
            l.get("params")
                .and_then(|p| p.get(k))
                .map(csv_text)
                .unwrap_or_default()
        }));
        row.extend(["exit", "error", "outputs"].map(get));
        row.extend(rest.iter().map(|k| get(k)));
        out.push_str(
            &row.iter()
                .map(|f| csv_field(f))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}

/// A line without its timings, to compare runs of the same sweep.
pub fn without_timings(line: &Value) -> Value {
    let mut l = line.clone();
    if let Some(o) = l.as_object_mut() {
        for k in TIMINGS {
            o.remove(k);
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn csv_quotes_commas_quotes_and_newlines_and_joins_lists() {
        let lines = vec![
            json!({"index": 0, "input": "a,b.svg", "params": {"percent": 50}, "exit": 0,
                   "error": null, "outputs": ["x.fold", "x.png"], "steps": 10}),
            json!({"index": 1, "input": "c.svg", "params": {"percent": 100}, "exit": 1,
                   "error": "say \"no\"\nnow", "outputs": []}),
        ];
        let t = csv(&lines, &["percent".to_string()]);
        let rows: Vec<&str> = t.lines().collect();
        assert_eq!(
            rows[0],
            "index,input,param.percent,exit,error,outputs,steps"
        );
        assert_eq!(rows[1], "0,\"a,b.svg\",50,0,,x.fold; x.png,10");
        // The quoted newline continues the second row on the next text line.
        assert_eq!(rows[2], "1,c.svg,100,1,\"say \"\"no\"\"");
        assert_eq!(rows[3], "now\",,");
    }

    #[test]
    fn a_cut_off_line_is_reported_not_taken() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("results.jsonl");
        std::fs::write(&p, "{\"index\": 3, \"exit\": 0}\n{\"index\": 4, \"ex").unwrap();
        let (lines, warnings) = read_lines(&p).unwrap();
        assert_eq!(lines.len(), 1);
        assert_eq!(index_of(&lines[0]), Some(3));
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("results.jsonl:2"), "{warnings:?}");
    }
}
