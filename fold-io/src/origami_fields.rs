//! This project's own FOLD fields (custom keys with the `origami:` prefix), read into typed
//! fields of [`CreasePattern`] and written back from them:
//!
//! * `origami:edges_foldStiffness`: one entry per edge, a number ≥ 0 (that crease's stiffness,
//!   replacing `k_fold` or `k_facet`) or `null` (the global value) →
//!   [`CreasePattern::edge_fold_stiffness`];
//! * `origami:edges_foldStage`: one entry per edge, an integer stage ≥ 1 or `null` (every
//!   stage); the stages used must be 1, 2, …, K without gaps → [`CreasePattern::edge_fold_stage`]
//!   (SVG input carries the same as a `data-stage="K"` attribute, on an element or a group);
//! * `origami:vertices_fixed`: one entry per vertex, `true`/`false` (or 1/0) →
//!   [`CreasePattern::vertex_fixed`];
//! * `origami:vertices_force`: one entry per vertex, `[fx, fy, fz]` or `null` →
//!   [`CreasePattern::vertex_force`] (the implicit solver's loads, in the model's force units);
//! * `origami:vertices_displacement`: one entry per vertex, `[dx, dy, dz]` (input length
//!   units) or `null` → [`CreasePattern::vertex_displacement`] (prescribed displacements).
//!
//! Errors name the file, the field and the index.

use crate::error::{Error, Result};
use crate::pattern::CreasePattern;
use serde_json::{Map, Value};

/// The key of [`CreasePattern::edge_fold_stiffness`].
pub const EDGES_FOLD_STIFFNESS: &str = "origami:edges_foldStiffness";
/// The key of [`CreasePattern::edge_fold_stage`].
pub const EDGES_FOLD_STAGE: &str = "origami:edges_foldStage";
/// The key of [`CreasePattern::vertex_fixed`].
pub const VERTICES_FIXED: &str = "origami:vertices_fixed";
/// The key of [`CreasePattern::vertex_force`].
pub const VERTICES_FORCE: &str = "origami:vertices_force";
/// The key of [`CreasePattern::vertex_displacement`].
pub const VERTICES_DISPLACEMENT: &str = "origami:vertices_displacement";

/// A per-vertex list of `[x, y, z]` or `null` (2 numbers read as z = 0).
fn vectors(v: &Value, field: &str, want: usize, file: &str) -> Result<Vec<Option<[f64; 3]>>> {
    let items = list(v, field, want, "vertices", file)?;
    items
        .iter()
        .enumerate()
        .map(|(i, x)| match x {
            Value::Null => Ok(None),
            Value::Array(a) if a.len() == 2 || a.len() == 3 => {
                let mut out = [0.0; 3];
                for (k, c) in a.iter().enumerate() {
                    out[k] = c.as_f64().filter(|f| f.is_finite()).ok_or_else(|| {
                        Error::invalid(file, format!("{field}[{i}][{k}] is not a finite number"))
                    })?;
                }
                Ok(Some(out))
            }
            _ => Err(Error::invalid(
                file,
                format!("{field}[{i}] is not [x, y, z] or null"),
            )),
        })
        .collect()
}

fn list<'a>(v: &'a Value, field: &str, want: usize, what: &str, file: &str) -> Result<&'a [Value]> {
    let list = v
        .as_array()
        .ok_or_else(|| Error::invalid(file, format!("{field} is not an array")))?;
    if list.len() != want {
        return Err(Error::invalid(
            file,
            format!(
                "{field} has {} entries but there are {want} {what}",
                list.len()
            ),
        ));
    }
    Ok(list)
}

/// Refuses a stage list whose stages are not 1, 2, …, K without gaps (`field` names it in
/// the message, e.g. `origami:edges_foldStage` or `data-stage`).
pub fn check_stages(stages: &[Option<u32>], field: &str, file: &str) -> Result<()> {
    let mut used: Vec<u32> = stages.iter().flatten().copied().collect();
    used.sort_unstable();
    used.dedup();
    if let Some(i) = stages.iter().position(|s| *s == Some(0)) {
        return Err(Error::invalid(
            file,
            format!("{field}[{i}] = 0: stages are numbered from 1"),
        ));
    }
    for (k, &s) in used.iter().enumerate() {
        if s != k as u32 + 1 {
            return Err(Error::invalid(
                file,
                format!(
                    "{field}: stage {} is missing (stages used: {}): number the stages 1, 2, …, K without gaps",
                    k + 1,
                    used.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// A per-edge list of numbers or `null`, each number read by `read` (its error completes
/// "FIELD[i] = n …").
fn per_edge_numbers<T>(
    v: &Value,
    field: &str,
    edges: usize,
    file: &str,
    read: impl Fn(&serde_json::Number) -> std::result::Result<T, &'static str>,
) -> Result<Vec<Option<T>>> {
    list(v, field, edges, "edges", file)?
        .iter()
        .enumerate()
        .map(|(i, x)| match x {
            Value::Null => Ok(None),
            Value::Number(n) => read(n)
                .map(Some)
                .map_err(|why| Error::invalid(file, format!("{field}[{i}] = {n} {why}"))),
            _ => Err(Error::invalid(
                file,
                format!("{field}[{i}] is not a number or null"),
            )),
        })
        .collect()
}

/// Moves the project's fields out of `cp.custom` into their typed fields, checked against
/// the pattern's edge and vertex counts.
pub(crate) fn take(cp: &mut CreasePattern, file: &str) -> Result<()> {
    if let Some(v) = cp.custom.shift_remove(EDGES_FOLD_STIFFNESS) {
        cp.edge_fold_stiffness =
            per_edge_numbers(&v, EDGES_FOLD_STIFFNESS, cp.edges.len(), file, |n| {
                n.as_f64()
                    .filter(|k| k.is_finite() && *k >= 0.0)
                    .ok_or("must be a number >= 0")
            })?;
    }
    if let Some(v) = cp.custom.shift_remove(EDGES_FOLD_STAGE) {
        cp.edge_fold_stage = per_edge_numbers(&v, EDGES_FOLD_STAGE, cp.edges.len(), file, |n| {
            n.as_u64()
                .and_then(|k| u32::try_from(k).ok())
                .ok_or("is not a whole number >= 1")
        })?;
        check_stages(&cp.edge_fold_stage, EDGES_FOLD_STAGE, file)?;
    }
    if let Some(v) = cp.custom.shift_remove(VERTICES_FIXED) {
        let items = list(&v, VERTICES_FIXED, cp.vertices.len(), "vertices", file)?;
        cp.vertex_fixed = items
            .iter()
            .enumerate()
            .map(|(i, x)| match x {
                Value::Bool(b) => Ok(*b),
                Value::Number(n) if n.as_f64() == Some(1.0) => Ok(true),
                Value::Number(n) if n.as_f64() == Some(0.0) => Ok(false),
                _ => Err(Error::invalid(
                    file,
                    format!("{VERTICES_FIXED}[{i}] is not true/false (or 1/0)"),
                )),
            })
            .collect::<Result<_>>()?;
    }
    if let Some(v) = cp.custom.shift_remove(VERTICES_FORCE) {
        cp.vertex_force = vectors(&v, VERTICES_FORCE, cp.vertices.len(), file)?;
    }
    if let Some(v) = cp.custom.shift_remove(VERTICES_DISPLACEMENT) {
        cp.vertex_displacement = vectors(&v, VERTICES_DISPLACEMENT, cp.vertices.len(), file)?;
    }
    Ok(())
}

/// Writes the typed fields that are set into the FOLD object `m`.
pub(crate) fn put(cp: &CreasePattern, m: &mut Map<String, Value>) {
    fn numbers<T: Copy + Into<Value>>(list: &[Option<T>]) -> Value {
        Value::Array(
            list.iter()
                .map(|k| k.map_or(Value::Null, Into::into))
                .collect(),
        )
    }
    if !cp.edge_fold_stiffness.is_empty() {
        m.insert(
            EDGES_FOLD_STIFFNESS.into(),
            numbers(&cp.edge_fold_stiffness),
        );
    }
    if !cp.edge_fold_stage.is_empty() {
        m.insert(EDGES_FOLD_STAGE.into(), numbers(&cp.edge_fold_stage));
    }
    if !cp.vertex_fixed.is_empty() {
        m.insert(VERTICES_FIXED.into(), Value::from(cp.vertex_fixed.clone()));
    }
    let vecs = |list: &[Option<[f64; 3]>]| {
        Value::Array(
            list.iter()
                .map(|v| v.map_or(Value::Null, |v| Value::from(v.to_vec())))
                .collect(),
        )
    };
    if !cp.vertex_force.is_empty() {
        m.insert(VERTICES_FORCE.into(), vecs(&cp.vertex_force));
    }
    if !cp.vertex_displacement.is_empty() {
        m.insert(VERTICES_DISPLACEMENT.into(), vecs(&cp.vertex_displacement));
    }
}
