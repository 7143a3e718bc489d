//! A sweep's manifest: reading it, checking every entry before any run, and listing its
//! runs (the inputs × the Cartesian product of the grid, in a fixed order).

use crate::app::{AppError, Exit};
use crate::cli::{Cli, Command, FoldArgs};
use crate::export;
use bar_hinge::Params;
use clap::CommandFactory;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// Options of `origami fold` a manifest may not set, and what to use instead.
const RESERVED: [(&str, &str); 5] = [
    ("out", "list the formats in \"outputs\""),
    (
        "json",
        "every run's --json object is its line in results.jsonl",
    ),
    ("curve", "add \"curve\" to \"outputs\""),
    ("help", "not an option of a run"),
    ("version", "not an option of a run"),
];

/// Top-level keys of a manifest.
const KEYS: [&str; 5] = [
    "inputs",
    "grid",
    "options",
    "outputs",
    "allow_outside_ranges",
];

/// One input pattern of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// The file to open.
    pub path: PathBuf,
    /// As recorded in the results: the path relative to the manifest's folder (or as matched,
    /// when outside it), with `/` separators.
    pub name: String,
}

/// One output of every run: a format of `origami fold --out`, or the implicit solver's
/// load curve.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// `--out NAME.ext` (one of [`export::FORMATS`]).
    File(String),
    /// `--curve NAME.curve.jsonl`.
    Curve,
}

impl Output {
    /// The file's suffix after the run's name.
    pub fn suffix(&self) -> String {
        match self {
            Output::File(ext) => format!(".{ext}"),
            Output::Curve => ".curve.jsonl".into(),
        }
    }

    fn label(&self) -> &str {
        match self {
            Output::File(ext) => ext,
            Output::Curve => "curve",
        }
    }
}

/// A checked manifest.
#[derive(Clone, Debug)]
pub struct Manifest {
    /// The manifest's path, for messages.
    pub path: PathBuf,
    /// The inputs, each glob's matches sorted, in the manifest's order, without repeats.
    pub inputs: Vec<Input>,
    /// The grid: option name and its values, in the manifest's order.
    pub grid: Vec<(String, Vec<Value>)>,
    /// Options every run shares.
    pub options: Vec<(String, Value)>,
    /// What each run writes.
    pub outputs: Vec<Output>,
    /// Whether values outside [`Params::RANGES`] (Origami Simulator's slider ranges) run.
    pub allow_outside_ranges: bool,
}

/// One run: an input and one point of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Its index: input-major, then the grid keys in order, the last varying fastest.
    pub index: usize,
    /// Index into [`Manifest::inputs`].
    pub input: usize,
    /// The grid's values for this run, by key.
    pub params: Map<String, Value>,
    /// The stable file name of its outputs, without extension.
    pub name: String,
}

/// Whether each long option of `origami fold` takes a value (`false`: a flag).
fn fold_options() -> Vec<(String, bool)> {
    let cmd = Cli::command();
    let Some(fold) = cmd.find_subcommand("fold") else {
        return Vec::new();
    };
    fold.get_arguments()
        .filter_map(|a| {
            let long = a.get_long()?;
            Some((long.to_string(), a.get_action().takes_values()))
        })
        .collect()
}

impl Manifest {
    /// Reads and checks the manifest at `path`: every key, every value (parsed as `origami
    /// fold` parses it and checked as it checks it), every combination, and every input glob
    /// (each must match a file). Errors name the manifest, the key and the entry.
    pub fn read(path: &Path) -> Result<Manifest, AppError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| AppError::input(format!("{}: cannot read: {e}", path.display())))?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| AppError::input(format!("{}: not JSON: {e}", path.display())))?;
        let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
        Self::from_value(path, &base, &v)
    }

    /// As [`Manifest::read`], from JSON already parsed; globs relative to `base`.
    pub fn from_value(path: &Path, base: &Path, v: &Value) -> Result<Manifest, AppError> {
        let bad = |what: &str| AppError::input(format!("{}: {what}", path.display()));
        let obj = v
            .as_object()
            .ok_or_else(|| bad("a manifest is a JSON object with \"inputs\", \"grid\", \"options\" and \"outputs\""))?;
        for k in obj.keys() {
            if !KEYS.contains(&k.as_str()) {
                return Err(bad(&format!(
                    "unknown key {k:?} (a manifest has {})",
                    KEYS.join(", ")
                )));
            }
        }
        let inputs = match obj.get("inputs") {
            Some(Value::Array(a)) if !a.is_empty() => a,
            _ => return Err(bad("\"inputs\" must be a non-empty list of files or globs")),
        };
        let mut patterns = Vec::new();
        for (i, p) in inputs.iter().enumerate() {
            match p.as_str() {
                Some(s) if !s.is_empty() => patterns.push(s.to_string()),
                _ => {
                    return Err(bad(&format!(
                        "inputs[{i}]: give a path or glob as a string"
                    )))
                }
            }
        }
        let entries = |key: &str| -> Result<Vec<(String, Value)>, AppError> {
            match obj.get(key) {
                None => Ok(Vec::new()),
                Some(Value::Object(m)) => {
                    Ok(m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
                }
                Some(_) => Err(bad(&format!(
                    "\"{key}\" must be an object of option: value"
                ))),
            }
        };
        let options = entries("options")?;
        let mut grid = Vec::new();
        for (k, v) in entries("grid")? {
            match v {
                Value::Array(a) if !a.is_empty() => grid.push((k, a)),
                _ => {
                    return Err(bad(&format!(
                        "grid.{k}: give a non-empty list of values (one value for all runs goes in \"options\")"
                    )))
                }
            }
        }
        let outputs = match obj.get("outputs") {
            None => Vec::new(),
            Some(Value::Array(a)) => {
                let mut out = Vec::new();
                for (i, o) in a.iter().enumerate() {
                    let o = match o.as_str() {
                        Some("curve") => Output::Curve,
                        Some(e) if export::FORMATS.contains(&e) => Output::File(e.to_string()),
                        _ => {
                            return Err(bad(&format!(
                                "outputs[{i}] = {o}: give one of {}, curve",
                                export::FORMATS.join(", ")
                            )))
                        }
                    };
                    if out.contains(&o) {
                        return Err(bad(&format!(
                            "outputs[{i}]: {:?} is listed twice",
                            o.label()
                        )));
                    }
                    out.push(o);
                }
                out
            }
            Some(_) => {
                return Err(bad(
                    "\"outputs\" must be a list such as [\"fold\", \"png\"]",
                ))
            }
        };
        let allow_outside_ranges = match obj.get("allow_outside_ranges") {
            None => false,
            Some(Value::Bool(b)) => *b,
            Some(_) => return Err(bad("\"allow_outside_ranges\" is true or false")),
        };
        let m = Manifest {
            path: path.to_path_buf(),
            inputs: expand_inputs(path, base, &patterns)?,
            grid,
            options,
            outputs,
            allow_outside_ranges,
        };
        m.check()?;
        Ok(m)
    }

    /// How many runs: inputs × the product of the grid's lengths.
    pub fn runs(&self) -> usize {
        self.inputs.len() * self.grid_points()
    }

    fn grid_points(&self) -> usize {
        self.grid.iter().map(|(_, v)| v.len()).product()
    }

    /// Run `index` (below [`Manifest::runs`]).
    pub fn run(&self, index: usize) -> RunSpec {
        let g = self.grid_points();
        let input = index / g;
        let mut rest = index % g;
        let mut picks = vec![0; self.grid.len()];
        for (k, (_, values)) in self.grid.iter().enumerate().rev() {
            picks[k] = rest % values.len();
            rest /= values.len();
        }
        let params: Map<String, Value> = self
            .grid
            .iter()
            .zip(&picks)
            .map(|((k, v), &i)| (k.clone(), v[i].clone()))
            .collect();
        let width = (self.runs().saturating_sub(1)).to_string().len().max(4);
        let stem = Path::new(&self.inputs[input].name)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut name = format!("{index:0width$}_{}", sanitize(&stem));
        for (k, v) in &params {
            name.push('_');
            name.push_str(&sanitize(k));
            match v {
                Value::Bool(true) => {}
                other => {
                    name.push('=');
                    name.push_str(&sanitize(&value_text(other)));
                }
            }
        }
        // File names stay well under the 255 bytes most file systems allow; the index alone
        // keeps them unique.
        let name: String = name.chars().take(160).collect();
        RunSpec {
            index,
            input,
            params,
            name,
        }
    }

    /// The `origami fold` options of run `spec` (without input and outputs): the shared
    /// options, then its grid values; `--threads 1` unless the manifest sets threads.
    pub fn args(&self, spec: &RunSpec) -> Result<Vec<String>, AppError> {
        let mut args = Vec::new();
        for (k, v) in &self.options {
            args.extend(self.option_args(k, v, &format!("options.{k}"))?);
        }
        for (k, v) in &spec.params {
            args.extend(self.option_args(k, v, &format!("grid.{k}"))?);
        }
        if !self.sets("threads") {
            args.push("--threads=1".to_string());
        }
        Ok(args)
    }

    fn sets(&self, key: &str) -> bool {
        self.options.iter().any(|(k, _)| k == key) || self.grid.iter().any(|(k, _)| k == key)
    }

    fn bad(&self, what: String) -> AppError {
        AppError::input(format!("{}: {what}", self.path.display()))
    }

    /// `--key value`, `--key` (a flag set true) or nothing (a flag set false).
    fn option_args(&self, key: &str, v: &Value, at: &str) -> Result<Vec<String>, AppError> {
        if let Some((_, why)) = RESERVED.iter().find(|(k, _)| *k == key) {
            return Err(self.bad(format!("{at}: a sweep sets --{key} itself ({why})")));
        }
        let known = fold_options();
        let Some((_, takes_value)) = known.iter().find(|(k, _)| k == key) else {
            let names: Vec<&str> = known
                .iter()
                .map(|(k, _)| k.as_str())
                .filter(|k| !RESERVED.iter().any(|(r, _)| r == k))
                .collect();
            return Err(self.bad(format!(
                "{at}: unknown option {key:?} (options of origami fold: {})",
                names.join(", ")
            )));
        };
        let flag = format!("--{key}");
        Ok(match (takes_value, v) {
            (false, Value::Bool(true)) => vec![flag],
            (false, Value::Bool(false)) => vec![],
            (false, other) => {
                return Err(self.bad(format!(
                    "{at} = {other}: --{key} is a flag: give true or false"
                )))
            }
            // `--key=value`: a negative number is the option's value, not another option.
            (true, Value::Number(_) | Value::String(_)) => {
                vec![format!("{flag}={}", value_text(v))]
            }
            (true, other) => {
                return Err(self.bad(format!("{at} = {other}: give --{key} a number or a string")))
            }
        })
    }

    /// Parses `args` as `origami fold INPUT args` would and checks them as it would: all of
    /// [`FoldArgs::check`] when `whole` (a run's options), only each value alone otherwise
    /// (one manifest entry).
    fn parse(&self, args: &[String], whole: bool) -> Result<FoldArgs, String> {
        let argv = ["origami", "fold", "input.fold"]
            .into_iter()
            .map(String::from)
            .chain(args.iter().cloned());
        let cli = <Cli as clap::Parser>::try_parse_from(argv).map_err(|e| {
            let text = e.to_string();
            let line = text.lines().next().unwrap_or("").trim();
            line.strip_prefix("error: ").unwrap_or(line).to_string()
        })?;
        let Command::Fold { fold, .. } = cli.command else {
            return Err("not a fold".into());
        };
        if whole {
            fold.check()
        } else {
            fold.check_values()
        }
        .map_err(|e| e.message)?;
        if !self.allow_outside_ranges {
            let mut p = fold.params();
            for (r, v) in Params::RANGES.iter().zip(p.values_mut()) {
                if *v < r.min || *v > r.max {
                    let key = match r.name {
                        "fold_percent" => "percent".to_string(),
                        n => n.replace('_', "-"),
                    };
                    return Err(format!(
                        "{key} = {v} is outside {} … {} (Origami Simulator's range, Params::RANGES); set \"allow_outside_ranges\": true to run it anyway",
                        r.min, r.max
                    ));
                }
            }
        }
        Ok(fold)
    }

    /// Every entry alone, then every run: all before any run starts.
    fn check(&self) -> Result<(), AppError> {
        for (k, _) in &self.options {
            if self.grid.iter().any(|(g, _)| g == k) {
                return Err(self.bad(format!("{k} is in both \"grid\" and \"options\": keep one")));
            }
        }
        // Each entry alone: its value (a number, a choice, a range).
        let entries = self
            .options
            .iter()
            .map(|(k, v)| (format!("options.{k}"), k, v))
            .chain(self.grid.iter().flat_map(|(k, values)| {
                values
                    .iter()
                    .enumerate()
                    .map(move |(i, v)| (format!("grid.{k}[{i}]"), k, v))
            }));
        for (at, k, v) in entries {
            let args = self.option_args(k, v, &at)?;
            self.parse(&args, false)
                .map_err(|e| self.bad(format!("{at} = {v}: {e}")))?;
        }
        if self.runs() > 10_000_000 {
            return Err(self.bad(format!(
                "{} runs: split the sweep into several manifests",
                self.runs()
            )));
        }
        // Combinations: the inputs do not change how options parse, so one input's worth.
        for i in 0..self.grid_points() {
            let spec = self.run(i);
            let args = self.args(&spec)?;
            self.parse(&args, true)
                .map_err(|e| self.bad(format!("run {i} ({}): {e}", describe(&spec.params))))?;
        }
        Ok(())
    }

    /// What `sweep.json` records of this sweep (the same from every shard).
    pub fn record(&self) -> Value {
        let grid: Map<String, Value> = self
            .grid
            .iter()
            .map(|(k, v)| (k.clone(), Value::from(v.clone())))
            .collect();
        let options: Map<String, Value> = self.options.iter().cloned().collect();
        serde_json::json!({
            "format": "origami-sweep/1",
            "runs": self.runs(),
            "inputs": self.inputs.iter().map(|i| i.name.clone()).collect::<Vec<_>>(),
            "grid": grid,
            "options": options,
            "outputs": self.outputs.iter().map(|o| o.label().to_string()).collect::<Vec<_>>(),
            "allow_outside_ranges": self.allow_outside_ranges,
        })
    }
}

/// `key=value, …` for messages.
pub fn describe(params: &Map<String, Value>) -> String {
    if params.is_empty() {
        return "no grid values".into();
    }
    params
        .iter()
        .map(|(k, v)| format!("{k}={}", value_text(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A value as an option's text: numbers as JSON writes them, strings as they are.
fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Letters, digits, `.`, `-` and `+` kept; anything else becomes `_`.
fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Each pattern's matches (relative to `base` unless absolute), sorted, in the manifest's
/// order, repeats dropped; a pattern that matches no file is an error.
fn expand_inputs(path: &Path, base: &Path, patterns: &[String]) -> Result<Vec<Input>, AppError> {
    let mut out: Vec<Input> = Vec::new();
    for (i, p) in patterns.iter().enumerate() {
        let full = if Path::new(p).is_absolute() {
            p.clone()
        } else {
            let prefix = glob::Pattern::escape(&base.to_string_lossy());
            if prefix.is_empty() {
                p.clone()
            } else {
                format!("{prefix}/{p}")
            }
        };
        let paths = glob::glob(&full).map_err(|e| {
            AppError::input(format!(
                "{}: inputs[{i}] = {p:?}: not a glob: {e}",
                path.display()
            ))
        })?;
        let mut found: Vec<PathBuf> = paths
            .filter_map(Result::ok)
            .filter(|f| f.is_file())
            .collect();
        found.sort();
        if found.is_empty() {
            return Err(AppError::new(
                Exit::BadInput,
                format!(
                    "{}: inputs[{i}] = {p:?}: no file matches (globs are relative to the manifest's folder)",
                    path.display()
                ),
            ));
        }
        for f in found {
            let name = f
                .strip_prefix(base)
                .unwrap_or(&f)
                .to_string_lossy()
                .replace('\\', "/");
            if !out.iter().any(|o| o.path == f) {
                out.push(Input { path: f, name });
            }
        }
    }
    Ok(out)
}
