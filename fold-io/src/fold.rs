//! FOLD (spec 1.0–1.2) reading and writing.

use crate::error::{Error, Result};
use crate::pattern::{Assignment, CreasePattern, Edge};
use serde_json::{Map, Value};

/// Options for [`read_fold`].
#[derive(Clone, Debug, PartialEq)]
pub struct FoldReadOptions {
    /// Which frame to read: 0 is the file's top level, `k` is `file_frames[k - 1]`.
    /// Default 0.
    pub frame: usize,
}

impl FoldReadOptions {
    /// Frame 0.
    pub const DEFAULT: FoldReadOptions = FoldReadOptions { frame: 0 };

    /// Reads frame `frame` instead.
    pub fn with_frame(mut self, frame: usize) -> Self {
        self.frame = frame;
        self
    }
}

impl Default for FoldReadOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How many frames a FOLD text has (1 + the length of `file_frames`).
pub fn count_frames(value: &Value) -> usize {
    1 + value
        .get("file_frames")
        .and_then(Value::as_array)
        .map_or(0, Vec::len)
}

/// Reads a FOLD file's text. `file` names the file in errors and warnings.
pub fn read_fold(text: &str, file: &str, options: &FoldReadOptions) -> Result<CreasePattern> {
    let root: Value = serde_json::from_str(text).map_err(|e| Error::Json {
        file: file.to_string(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let Value::Object(root_map) = &root else {
        return Err(Error::invalid(file, "the top level is not a JSON object"));
    };
    let frames = count_frames(&root);
    if options.frame >= frames {
        return Err(Error::invalid(
            file,
            format!(
                "frame {} requested but the file has {} frame(s) (0..{})",
                options.frame,
                frames,
                frames - 1
            ),
        ));
    }
    let frame = resolve_frame(root_map, options.frame, file, 0)?;
    let mut cp = CreasePattern::default();
    let mut warnings = Vec::new();

    for (k, v) in root_map {
        if k.starts_with("file_") && k != "file_frames" {
            cp.file_meta.insert(k.clone(), v.clone());
        }
    }
    for (k, v) in &frame {
        if k.contains(':') {
            cp.custom.insert(k.clone(), v.clone());
        }
    }
    cp.frame_classes = string_list(&frame, "frame_classes", file)?;
    cp.frame_attributes = string_list(&frame, "frame_attributes", file)?;
    cp.frame_unit = opt_string(&frame, "frame_unit", file)?;
    cp.frame_title = opt_string(&frame, "frame_title", file)?;

    // Vertices.
    let coords = match frame.get("vertices_coords") {
        Some(v) => array(v, "vertices_coords", file)?,
        None => {
            return Err(Error::invalid(
                file,
                "no vertices_coords: a crease pattern needs vertices",
            ))
        }
    };
    if coords.is_empty() {
        return Err(Error::invalid(
            file,
            "vertices_coords is empty: a crease pattern needs vertices",
        ));
    }
    cp.dimension = 2;
    for (i, c) in coords.iter().enumerate() {
        let field = format!("vertices_coords[{i}]");
        let c = array(c, &field, file)?;
        if c.len() < 2 || c.len() > 3 {
            return Err(Error::invalid(
                file,
                format!("{field} has {} coordinates; expected 2 or 3", c.len()),
            ));
        }
        let mut p = [0.0; 3];
        for (k, x) in c.iter().enumerate() {
            p[k] = number(x, &format!("{field}[{k}]"), file)?;
        }
        if c.len() == 3 {
            cp.dimension = 3;
        }
        cp.vertices.push(p);
    }
    let nv = cp.vertices.len();

    // Edges.
    let mut edges_vertices: Vec<[usize; 2]> = Vec::new();
    if let Some(ev) = frame.get("edges_vertices") {
        for (i, e) in array(ev, "edges_vertices", file)?.iter().enumerate() {
            let field = format!("edges_vertices[{i}]");
            let e = array(e, &field, file)?;
            if e.len() != 2 {
                return Err(Error::invalid(
                    file,
                    format!("{field} has {} entries; an edge has 2 vertices", e.len()),
                ));
            }
            let a = index(&e[0], &format!("{field}[0]"), nv, "vertices", file)?;
            let b = index(&e[1], &format!("{field}[1]"), nv, "vertices", file)?;
            edges_vertices.push([a, b]);
        }
    } else if let Some(vv) = frame.get("vertices_vertices") {
        warnings.push(format!(
            "{file}: no edges_vertices; edges built from vertices_vertices"
        ));
        for (i, list) in array(vv, "vertices_vertices", file)?.iter().enumerate() {
            if i >= nv {
                return Err(Error::invalid(
                    file,
                    format!(
                        "vertices_vertices has {} entries but there are {nv} vertices",
                        i + 1
                    ),
                ));
            }
            let field = format!("vertices_vertices[{i}]");
            for (k, j) in array(list, &field, file)?.iter().enumerate() {
                let j = index(j, &format!("{field}[{k}]"), nv, "vertices", file)?;
                if i < j {
                    edges_vertices.push([i, j]);
                }
            }
        }
    }
    let ne = edges_vertices.len();

    let assignments: Vec<Assignment> = match frame.get("edges_assignment") {
        Some(v) => {
            let list = parallel(v, "edges_assignment", ne, "edges_vertices", file)?;
            let mut out = Vec::with_capacity(ne);
            for (i, a) in list.iter().enumerate() {
                let field = format!("edges_assignment[{i}]");
                let s = a.as_str().ok_or_else(|| {
                    Error::invalid(file, format!("{field} is {}, expected a letter", kind(a)))
                })?;
                out.push(Assignment::from_letter(s).ok_or_else(|| {
                    Error::invalid(
                        file,
                        format!("{field} is {s:?}, not one of the FOLD assignments B M V F U C J"),
                    )
                })?);
            }
            out
        }
        None => Vec::new(),
    };

    let (angle_key, angle_value) =
        match (frame.get("edges_foldAngle"), frame.get("edges_foldAngles")) {
            (Some(v), _) => ("edges_foldAngle", Some(v)),
            (None, Some(v)) => {
                warnings.push(format!(
                    "{file}: edges_foldAngles is the pre-1.1 name of edges_foldAngle; read as such"
                ));
                ("edges_foldAngles", Some(v))
            }
            (None, None) => ("edges_foldAngle", None),
        };
    let angles: Option<Vec<Option<f64>>> = match angle_value {
        Some(v) => {
            let list = parallel(v, angle_key, ne, "edges_vertices", file)?;
            let mut out = Vec::with_capacity(ne);
            for (i, a) in list.iter().enumerate() {
                if a.is_null() {
                    out.push(None);
                } else {
                    let x = number(a, &format!("{angle_key}[{i}]"), file)?;
                    out.push(Some(x));
                }
            }
            Some(out)
        }
        None => None,
    };
    if frame.get("edges_length").is_none() && frame.get("edges_lengths").is_some() {
        warnings.push(format!(
            "{file}: edges_lengths is the pre-1.1 name of edges_length; lengths are recomputed from the coordinates"
        ));
    }

    let assignments = if assignments.is_empty() && ne > 0 {
        match &angles {
            Some(angles) => {
                warnings.push(format!(
                    "{file}: no edges_assignment; assignments inferred from edges_foldAngle (positive V, negative M, zero or null U)"
                ));
                angles
                    .iter()
                    .map(|a| match a {
                        Some(x) if *x > 0.0 => Assignment::Valley,
                        Some(x) if *x < 0.0 => Assignment::Mountain,
                        _ => Assignment::Unassigned,
                    })
                    .collect()
            }
            None => {
                warnings.push(format!(
                    "{file}: no edges_assignment; every edge read as U (unassigned, free hinge)"
                ));
                vec![Assignment::Unassigned; ne]
            }
        }
    } else {
        assignments
    };
    if angles.is_none() && ne > 0 {
        warnings.push(format!(
            "{file}: no edges_foldAngle; M edges get -180, V +180, F/J 0, B/C/U free"
        ));
    }
    for (i, v) in edges_vertices.iter().enumerate() {
        let assignment = assignments[i];
        let fold_angle = match &angles {
            Some(a) => a[i],
            None => assignment.default_fold_angle(),
        };
        cp.edges.push(Edge {
            vertices: *v,
            assignment,
            fold_angle,
        });
    }

    // Faces.
    if frame.get("faces_vertices").is_none() && ne > 0 {
        warnings.push(format!(
            "{file}: no faces_vertices; faces will be traced from the edges"
        ));
    }
    if let Some(fv) = frame.get("faces_vertices") {
        for (i, f) in array(fv, "faces_vertices", file)?.iter().enumerate() {
            let field = format!("faces_vertices[{i}]");
            let list = array(f, &field, file)?;
            let mut face = Vec::with_capacity(list.len());
            for (k, v) in list.iter().enumerate() {
                face.push(index(v, &format!("{field}[{k}]"), nv, "vertices", file)?);
            }
            if face.len() < 3 {
                return Err(Error::invalid(
                    file,
                    format!(
                        "{field} has {} vertices; a face needs at least 3",
                        face.len()
                    ),
                ));
            }
            cp.faces.push(face);
        }
    }
    crate::origami_fields::take(&mut cp, file)?;
    cp.warnings = warnings;
    Ok(cp)
}

fn resolve_frame(
    root: &Map<String, Value>,
    k: usize,
    file: &str,
    depth: usize,
) -> Result<Map<String, Value>> {
    if depth > 64 {
        return Err(Error::invalid(
            file,
            "frame_parent chain is longer than 64 frames or loops",
        ));
    }
    if k == 0 {
        let mut m = root.clone();
        m.remove("file_frames");
        return Ok(m);
    }
    let frames = root
        .get("file_frames")
        .and_then(Value::as_array)
        .ok_or_else(|| Error::invalid(file, "file_frames is not an array"))?;
    let Some(Value::Object(frame)) = frames.get(k - 1) else {
        return Err(Error::invalid(
            file,
            format!("file_frames[{}] is not an object", k - 1),
        ));
    };
    let inherit = frame.get("frame_inherit").and_then(Value::as_bool) == Some(true);
    if !inherit {
        return Ok(frame.clone());
    }
    let parent = match frame.get("frame_parent") {
        Some(p) => p.as_u64().ok_or_else(|| {
            Error::invalid(
                file,
                format!("file_frames[{}].frame_parent is not a frame index", k - 1),
            )
        })? as usize,
        None => 0,
    };
    if parent >= count_frames(&Value::Object(root.clone())) {
        return Err(Error::invalid(
            file,
            format!(
                "file_frames[{}].frame_parent is {parent}, past the last frame",
                k - 1
            ),
        ));
    }
    let mut merged = resolve_frame(root, parent, file, depth + 1)?;
    for (key, v) in frame {
        merged.insert(key.clone(), v.clone());
    }
    Ok(merged)
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn array<'a>(v: &'a Value, field: &str, file: &str) -> Result<&'a Vec<Value>> {
    v.as_array()
        .ok_or_else(|| Error::invalid(file, format!("{field} is {}, expected an array", kind(v))))
}

fn parallel<'a>(
    v: &'a Value,
    field: &str,
    n: usize,
    other: &str,
    file: &str,
) -> Result<&'a Vec<Value>> {
    let list = array(v, field, file)?;
    if list.len() != n {
        return Err(Error::invalid(
            file,
            format!(
                "{field} has {} entries but {other} has {n}; these parallel arrays must be the same length",
                list.len()
            ),
        ));
    }
    Ok(list)
}

fn number(v: &Value, field: &str, file: &str) -> Result<f64> {
    let x = v.as_f64().ok_or_else(|| {
        Error::invalid(file, format!("{field} is {}, expected a number", kind(v)))
    })?;
    if !x.is_finite() {
        return Err(Error::invalid(
            file,
            format!("{field} is not a finite number"),
        ));
    }
    Ok(x)
}

fn index(v: &Value, field: &str, n: usize, what: &str, file: &str) -> Result<usize> {
    let i = v.as_u64().ok_or_else(|| {
        Error::invalid(
            file,
            format!("{field} is {v}, expected a non-negative integer index"),
        )
    })?;
    if i as usize >= n {
        return Err(Error::invalid(
            file,
            format!(
                "{field} is {i}, out of range: there are {n} {what} (0..{})",
                n.saturating_sub(1)
            ),
        ));
    }
    Ok(i as usize)
}

fn string_list(frame: &Map<String, Value>, field: &str, file: &str) -> Result<Vec<String>> {
    match frame.get(field) {
        None => Ok(Vec::new()),
        Some(v) => array(v, field, file)?
            .iter()
            .enumerate()
            .map(|(i, s)| {
                s.as_str().map(str::to_string).ok_or_else(|| {
                    Error::invalid(
                        file,
                        format!("{field}[{i}] is {}, expected a string", kind(s)),
                    )
                })
            })
            .collect(),
    }
}

fn opt_string(frame: &Map<String, Value>, field: &str, file: &str) -> Result<Option<String>> {
    match frame.get(field) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.clone())),
        Some(v) => Err(Error::invalid(
            file,
            format!("{field} is {}, expected a string", kind(v)),
        )),
    }
}

/// Options for [`write_fold`].
#[derive(Clone, Debug, PartialEq)]
pub struct FoldWriteOptions {
    /// `file_creator` written when the pattern has none. Default `"origami-rs"`.
    pub creator: &'static str,
    /// Write 2D coordinates when the pattern was read as 2D and every z is still 0.
    /// Default true.
    pub compact_2d: bool,
}

impl FoldWriteOptions {
    /// The defaults.
    pub const DEFAULT: FoldWriteOptions = FoldWriteOptions {
        creator: "origami-rs",
        compact_2d: true,
    };
}

impl Default for FoldWriteOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn num(x: f64) -> Value {
    // Normalise -0.0 so output is stable; non-finite values cannot reach here from valid
    // patterns, but write null rather than panic if they do.
    let x = if x == 0.0 { 0.0 } else { x };
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// Writes a crease pattern or folded form as FOLD 1.2 JSON text.
pub fn write_fold(cp: &CreasePattern, options: &FoldWriteOptions) -> String {
    format_object(&fold_object(cp, options))
}

/// Writes `cp` as the file's top level (frame 0) with `frames` as its `file_frames` (FOLD
/// objects, e.g. `frame_inherit: true` frames holding only what changes): a multi-frame
/// FOLD 1.2 file that [`read_fold`] reads frame by frame.
pub fn write_fold_frames(
    cp: &CreasePattern,
    frames: Vec<Value>,
    options: &FoldWriteOptions,
) -> String {
    let mut m = fold_object(cp, options);
    m.insert("file_frames".into(), Value::Array(frames));
    format_object(&m)
}

/// The FOLD object of `cp`.
fn fold_object(cp: &CreasePattern, options: &FoldWriteOptions) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("file_spec".into(), Value::from(1.2));
    for (k, v) in &cp.file_meta {
        if k != "file_spec" {
            m.insert(k.clone(), v.clone());
        }
    }
    if !m.contains_key("file_creator") {
        m.insert("file_creator".into(), Value::from(options.creator));
    }
    if !cp.frame_classes.is_empty() {
        m.insert(
            "frame_classes".into(),
            Value::from(cp.frame_classes.clone()),
        );
    }
    if !cp.frame_attributes.is_empty() {
        m.insert(
            "frame_attributes".into(),
            Value::from(cp.frame_attributes.clone()),
        );
    }
    if let Some(t) = &cp.frame_title {
        m.insert("frame_title".into(), Value::from(t.clone()));
    }
    if let Some(u) = &cp.frame_unit {
        m.insert("frame_unit".into(), Value::from(u.clone()));
    }
    let flat = options.compact_2d && cp.dimension < 3 && cp.vertices.iter().all(|p| p[2] == 0.0);
    let coords: Vec<Value> = cp
        .vertices
        .iter()
        .map(|p| {
            if flat {
                Value::Array(vec![num(p[0]), num(p[1])])
            } else {
                Value::Array(vec![num(p[0]), num(p[1]), num(p[2])])
            }
        })
        .collect();
    m.insert("vertices_coords".into(), Value::Array(coords));
    m.insert(
        "edges_vertices".into(),
        Value::Array(
            cp.edges
                .iter()
                .map(|e| Value::from(vec![e.vertices[0], e.vertices[1]]))
                .collect(),
        ),
    );
    m.insert(
        "edges_assignment".into(),
        Value::Array(
            cp.edges
                .iter()
                .map(|e| Value::from(e.assignment.letter().to_string()))
                .collect(),
        ),
    );
    m.insert(
        "edges_foldAngle".into(),
        Value::Array(
            cp.edges
                .iter()
                .map(|e| e.fold_angle.map_or(Value::Null, num))
                .collect(),
        ),
    );
    if !cp.faces.is_empty() {
        m.insert(
            "faces_vertices".into(),
            Value::Array(cp.faces.iter().map(|f| Value::from(f.clone())).collect()),
        );
    }
    for (k, v) in &cp.custom {
        m.insert(k.clone(), v.clone());
    }
    crate::origami_fields::put(cp, &mut m);
    m
}

/// One key per line; arrays one element per line: readable and diffable without the
/// one-number-per-line bulk of fully pretty-printed JSON.
fn format_object(m: &Map<String, Value>) -> String {
    let mut s = String::from("{\n");
    let n = m.len();
    for (i, (k, v)) in m.iter().enumerate() {
        s.push_str("  ");
        s.push_str(&Value::from(k.clone()).to_string());
        s.push_str(": ");
        match v {
            Value::Array(items) if !items.is_empty() => {
                s.push_str("[\n");
                for (j, item) in items.iter().enumerate() {
                    s.push_str("    ");
                    s.push_str(&item.to_string());
                    if j + 1 < items.len() {
                        s.push(',');
                    }
                    s.push('\n');
                }
                s.push_str("  ]");
            }
            _ => s.push_str(&v.to_string()),
        }
        if i + 1 < n {
            s.push(',');
        }
        s.push('\n');
    }
    s.push_str("}\n");
    s
}
