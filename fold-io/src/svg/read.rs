//! Reading an SVG crease pattern: walking the elements, their inherited stroke, opacity and
//! transform, and turning every crease-coloured outline into edges.

use super::css::{collect_css, parse_decls, Rule};
use super::transform::{apply, mul, parse_numbers, parse_transform, Affine, IDENTITY};
use super::tree::{line_col, parse_tree, Node, Tree};
use crate::color::{parse_color, stroke_assignment};
use crate::error::{Error, Result};
use crate::pattern::{Assignment, CreasePattern, Edge};
use std::collections::{BTreeMap, HashMap};

/// Options for [`read_svg`].
#[derive(Clone, Debug, PartialEq)]
pub struct SvgReadOptions {
    /// Largest distance, in user units before transforms, between a curve (path curves and
    /// arcs, circles, ellipses) and the line segments that replace it. Default 0.2.
    pub curve_tolerance: f64,
    /// Refuse files with more segments than this (bounded memory on hostile input).
    /// Default 2,000,000.
    pub max_segments: usize,
    /// Read the geometry as Origami Simulator does, for crease-mesh's app-compatible
    /// meshing: the coordinates of `line`, `rect`, `polygon` and `polyline` rounded to `f32`
    /// as a browser's SVG DOM stores them (path data stays `f64`; the rounding can tip a
    /// quad's diagonal), and path data walked as the app walks it: curves and arcs dropped
    /// (no point, no segment), and a relative command after one, or after a close-path,
    /// taken from the last point the app kept. Default false.
    pub app_compatible: bool,
}

impl SvgReadOptions {
    /// The defaults.
    pub const DEFAULT: SvgReadOptions = SvgReadOptions {
        curve_tolerance: 0.2,
        max_segments: 2_000_000,
        app_compatible: false,
    };

    /// Sets [`Self::app_compatible`].
    pub fn with_app_compatible(mut self, on: bool) -> Self {
        self.app_compatible = on;
        self
    }

    /// Sets [`Self::curve_tolerance`].
    pub fn with_curve_tolerance(mut self, tolerance: f64) -> Self {
        self.curve_tolerance = tolerance;
        self
    }
}

impl Default for SvgReadOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[derive(Clone)]
struct Inherited {
    transform: Affine,
    stroke: Option<String>,
    stroke_opacity: f64,
    opacity: f64,
    /// `data-stage`, from the element or its nearest group that has one.
    stage: Option<u32>,
}

struct Reader<'a> {
    file: &'a str,
    options: &'a SvgReadOptions,
    rules: Vec<Rule>,
    vertices: Vec<[f64; 3]>,
    vertex_index: HashMap<(u64, u64), usize>,
    edges: Vec<Edge>,
    /// Per edge, its element's `data-stage`.
    stages: Vec<Option<u32>>,
    ignored_colors: BTreeMap<String, usize>,
    ignored_elements: BTreeMap<String, usize>,
    /// Per vertex, [`CreasePattern::vertex_import_rank`].
    rank: Vec<[u64; 2]>,
    /// Per edge, [`CreasePattern::edge_import_rank`].
    edge_rank: Vec<u64>,
    /// Crease-coloured geometry elements met so far.
    elements: u64,
}

/// The rank of a point in Origami Simulator's import order (see
/// [`CreasePattern::vertex_import_rank`]): stroke type (3 bits), element kind (3 bits),
/// document order (34 bits), point within the element (24 bits).
fn import_rank(assignment: Assignment, kind: &str, element: u64, point: u64) -> u64 {
    let t = match assignment {
        Assignment::Border => 0,
        Assignment::Mountain => 1,
        Assignment::Valley => 2,
        Assignment::Cut => 3,
        Assignment::Flat | Assignment::Join => 4,
        Assignment::Unassigned => 5,
    };
    rank_bits(t, kind, element, point)
}

/// An edge's rank in the app's edge list: its groups come in another order than the points'
/// (cuts last).
fn edge_import_rank(assignment: Assignment, kind: &str, element: u64, segment: u64) -> u64 {
    let t = match assignment {
        Assignment::Border => 0,
        Assignment::Mountain => 1,
        Assignment::Valley => 2,
        Assignment::Flat | Assignment::Join => 3,
        Assignment::Unassigned => 4,
        Assignment::Cut => 5,
    };
    rank_bits(t, kind, element, segment)
}

fn rank_bits(t: u64, kind: &str, element: u64, point: u64) -> u64 {
    let k = match kind {
        "path" => 0,
        "line" => 1,
        "rect" => 2,
        "polygon" => 3,
        "polyline" => 4,
        _ => 5,
    };
    (t << 61) | (k << 58) | (element.min((1 << 34) - 1) << 24) | point.min((1 << 24) - 1)
}

const GEOMETRY: [&str; 7] = [
    "line", "path", "polyline", "polygon", "rect", "circle", "ellipse",
];
const STRUCTURAL: [&str; 7] = ["svg", "g", "title", "desc", "metadata", "style", "a"];

fn parse_opacity(v: &str) -> Option<f64> {
    let v = v.trim();
    let x = if let Some(p) = v.strip_suffix('%') {
        p.trim().parse::<f64>().ok()? / 100.0
    } else {
        v.parse::<f64>().ok()?
    };
    x.is_finite().then_some(x.clamp(0.0, 1.0))
}

impl Reader<'_> {
    fn err(&self, node: &Node, message: String) -> Error {
        Error::Syntax {
            file: self.file.into(),
            line: node.line,
            column: node.column,
            message: format!("<{}>: {message}", node.name),
        }
    }

    /// Properties declared on the node: presentation attributes, then CSS rules by
    /// specificity and order, then the `style` attribute, each overriding the one before.
    fn declared(&self, node: &Node) -> HashMap<String, String> {
        let mut props = HashMap::new();
        for key in [
            "stroke",
            "stroke-opacity",
            "opacity",
            "display",
            "visibility",
        ] {
            if let Some(v) = node.attr(key) {
                props.insert(key.to_string(), v.trim().to_string());
            }
        }
        let mut matched: Vec<&Rule> = self
            .rules
            .iter()
            .filter(|r| r.selector.matches(node))
            .collect();
        matched.sort_by_key(|r| (r.selector.specificity(), r.order));
        for r in matched {
            for (k, v) in &r.decls {
                props.insert(k.clone(), v.clone());
            }
        }
        if let Some(style) = node.attr("style") {
            for (k, v) in parse_decls(style) {
                props.insert(k, v);
            }
        }
        props
    }

    /// The vertex at `p`; `rank` is its point's place in the app's order, `fresh` false for
    /// a point that only repeats one the element gave (a closing point, a chain restarting
    /// after a close-path), which the app does not meet again.
    fn add_vertex(&mut self, p: [f64; 2], rank: u64, fresh: bool) -> usize {
        // SVG's y axis points down; flip it so faces read counter-clockwise from +z.
        let q = [p[0], if p[1] == 0.0 { 0.0 } else { -p[1] }];
        let key = (q[0].to_bits(), q[1].to_bits());
        if let Some(&i) = self.vertex_index.get(&key) {
            if fresh {
                let r = &mut self.rank[i];
                *r = [r[0].min(rank), r[1].max(rank)];
            }
            return i;
        }
        self.vertices.push([q[0], q[1], 0.0]);
        self.rank.push([rank, rank]);
        let i = self.vertices.len() - 1;
        self.vertex_index.insert(key, i);
        i
    }

    /// Walks the tree from the root in document order with an explicit stack (no recursion:
    /// nesting depth is bounded by memory only), each element inheriting from its parent.
    fn walk(&mut self, tree: &Tree, top: Inherited) -> Result<()> {
        let mut stack = vec![(tree.root, top)];
        while let Some((at, parent)) = stack.pop() {
            let node = tree.node(at);
            if let Some(inh) = self.visit(node, &parent)? {
                // Reversed, so that the first child is walked first.
                for &c in node.children.iter().rev() {
                    stack.push((c, inh.clone()));
                }
            }
        }
        Ok(())
    }

    /// One element: reads its geometry, or returns what its children inherit when they are
    /// to be walked (`None`: skipped, hidden, counted as ignored, or geometry).
    fn visit(&mut self, node: &Node, parent: &Inherited) -> Result<Option<Inherited>> {
        let name = node.name.as_str();
        if name.starts_with("{foreign}") {
            return Ok(None);
        }
        if matches!(
            name,
            "defs" | "symbol" | "clipPath" | "mask" | "marker" | "pattern"
        ) {
            return Ok(None);
        }
        let props = self.declared(node);
        let hidden = props.get("display").is_some_and(|d| d == "none");
        let mut inh = parent.clone();
        if let Some(t) = node.attr("transform") {
            let t = parse_transform(t).map_err(|m| self.err(node, m))?;
            inh.transform = mul(&parent.transform, &t);
        }
        if let Some(s) = props.get("stroke") {
            if s != "inherit" {
                inh.stroke = Some(s.clone());
            }
        }
        if let Some(v) = props.get("stroke-opacity") {
            if v != "inherit" {
                inh.stroke_opacity = parse_opacity(v).ok_or_else(|| {
                    self.err(node, format!("stroke-opacity {v:?} is not a number"))
                })?;
            }
        }
        if let Some(v) = node.attr("data-stage") {
            let k = v
                .trim()
                .parse::<u32>()
                .ok()
                .filter(|k| *k >= 1)
                .ok_or_else(|| {
                    self.err(
                        node,
                        format!("data-stage={v:?} is not a whole number >= 1 (the fold stage)"),
                    )
                })?;
            inh.stage = Some(k);
        }
        if let Some(v) = props.get("opacity") {
            let o = parse_opacity(v)
                .ok_or_else(|| self.err(node, format!("opacity {v:?} is not a number")))?;
            inh.opacity *= o;
        }
        if hidden {
            *self
                .ignored_elements
                .entry(format!("<{name}> with display:none"))
                .or_default() += 1;
            return Ok(None);
        }
        if GEOMETRY.contains(&name) {
            self.geometry(node, &inh)?;
            return Ok(None);
        }
        if !STRUCTURAL.contains(&name) {
            *self
                .ignored_elements
                .entry(format!("<{name}>"))
                .or_default() += 1;
            return Ok(None);
        }
        Ok(Some(inh))
    }

    fn num_attr(&self, node: &Node, key: &str) -> Result<f64> {
        match node.attr(key) {
            None => Ok(0.0),
            Some(v) => {
                let t = v.trim().trim_end_matches("px");
                t.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| self.err(node, format!("attribute {key}={v:?} is not a number")))
            }
        }
    }

    fn geometry(&mut self, node: &Node, inh: &Inherited) -> Result<()> {
        let stroke = inh.stroke.clone().unwrap_or_else(|| "none".to_string());
        let Some(assignment) = parse_color(&stroke).and_then(stroke_assignment) else {
            *self
                .ignored_colors
                .entry(stroke.trim().to_ascii_lowercase())
                .or_default() += 1;
            return Ok(());
        };
        let magnitude = 180.0 * inh.opacity * inh.stroke_opacity;
        let fold_angle = match assignment {
            Assignment::Mountain => Some(-magnitude),
            Assignment::Valley => Some(magnitude),
            Assignment::Flat => Some(0.0),
            _ => None,
        };
        let mut polylines = self.polylines(node)?;
        if self.options.app_compatible
            && matches!(node.name.as_str(), "line" | "rect" | "polygon" | "polyline")
        {
            for p in polylines.iter_mut().flatten() {
                *p = p.map(|x| x as f32 as f64);
            }
        }
        let element = self.elements;
        self.elements += 1;
        let mut previous_end: Option<[f64; 2]> = None;
        // Points in the element's order (a closing point repeats the first: same rank).
        let mut point = 0u64;
        for pl in polylines {
            let pts: Vec<[f64; 2]> = pl.iter().map(|p| apply(&inh.transform, *p)).collect();
            if pts.iter().flatten().any(|x| !x.is_finite()) {
                return Err(self.err(
                    node,
                    "a coordinate overflows to infinity after the transforms".into(),
                ));
            }
            let first = point;
            let n = pts.len();
            // A chain restarting where the last one ended, or closing on its first point,
            // repeats a point the app met once.
            let fresh = |k: usize| {
                !((k == 0 && previous_end == Some(pts[0]))
                    || (k + 1 == n && k > 0 && pts[k] == pts[0]))
            };
            let rank = |i: usize| import_rank(assignment, &node.name, element, first + i as u64);
            if n == 1 {
                // A lone point (app-compatible paths only): it has its place in the app's
                // order; with no edge, crease-mesh drops it as isolated.
                self.add_vertex(pts[0], rank(0), fresh(0));
            }
            for (k, w) in pts.windows(2).enumerate() {
                let a = self.add_vertex(w[0], rank(k), fresh(k));
                let b = self.add_vertex(w[1], rank(k + 1), fresh(k + 1));
                if self.edges.len() >= self.options.max_segments {
                    return Err(Error::invalid(
                        self.file,
                        format!(
                            "more than {} segments: refused to bound memory (raise SvgReadOptions::max_segments)",
                            self.options.max_segments
                        ),
                    ));
                }
                self.edges.push(Edge {
                    vertices: [a, b],
                    assignment,
                    fold_angle,
                });
                self.edge_rank.push(edge_import_rank(
                    assignment,
                    &node.name,
                    element,
                    first + k as u64,
                ));
                self.stages.push(inh.stage);
            }
            point += pts.len() as u64;
            previous_end = pts.last().copied();
        }
        Ok(())
    }

    /// The element's outline as polylines in its own user units (closed ones repeat the
    /// first point).
    fn polylines(&self, node: &Node) -> Result<Vec<Vec<[f64; 2]>>> {
        let tol = self.options.curve_tolerance.max(1e-9);
        Ok(match node.name.as_str() {
            "line" => vec![vec![
                [self.num_attr(node, "x1")?, self.num_attr(node, "y1")?],
                [self.num_attr(node, "x2")?, self.num_attr(node, "y2")?],
            ]],
            "polyline" | "polygon" => {
                let pts = node.attr("points").unwrap_or("");
                let nums = parse_numbers(pts)
                    .ok_or_else(|| self.err(node, format!("points {pts:?} has a bad number")))?;
                if nums.len() % 2 != 0 {
                    return Err(self.err(node, "points has an odd count of numbers".into()));
                }
                let mut pl: Vec<[f64; 2]> = nums.chunks(2).map(|c| [c[0], c[1]]).collect();
                if node.name == "polygon" && pl.len() > 2 {
                    pl.push(pl[0]);
                }
                vec![pl]
            }
            "rect" => {
                let (x, y) = (self.num_attr(node, "x")?, self.num_attr(node, "y")?);
                let (w, h) = (
                    self.num_attr(node, "width")?,
                    self.num_attr(node, "height")?,
                );
                vec![vec![[x, y], [x + w, y], [x + w, y + h], [x, y + h], [x, y]]]
            }
            "circle" | "ellipse" => {
                let (cx, cy) = (self.num_attr(node, "cx")?, self.num_attr(node, "cy")?);
                let (rx, ry) = if node.name == "circle" {
                    let r = self.num_attr(node, "r")?;
                    (r, r)
                } else {
                    (self.num_attr(node, "rx")?, self.num_attr(node, "ry")?)
                };
                let r = rx.abs().max(ry.abs());
                if r == 0.0 {
                    return Ok(Vec::new());
                }
                // A chord of angle 2π/n deviates from the circle by r (1 − cos(π/n)).
                let n = if tol >= r {
                    4
                } else {
                    ((std::f64::consts::PI / (1.0 - tol / r).acos()).ceil() as usize)
                        .clamp(4, 100_000)
                };
                let mut pl: Vec<[f64; 2]> = (0..n)
                    .map(|i| {
                        let t = std::f64::consts::TAU * i as f64 / n as f64;
                        [cx + rx * t.cos(), cy + ry * t.sin()]
                    })
                    .collect();
                pl.push(pl[0]);
                vec![pl]
            }
            "path" => self.path(node, tol)?,
            _ => Vec::new(),
        })
    }

    fn path(&self, node: &Node, tol: f64) -> Result<Vec<Vec<[f64; 2]>>> {
        let d = node.attr("d").unwrap_or("");
        let parsed = if self.options.app_compatible {
            crate::path_data::parse_path_as_app(d)
        } else {
            crate::path_data::parse_path(d, tol)
        };
        parsed.map_err(|e| {
            let (line, column) = line_col(d, e.offset.min(d.len()));
            self.err(
                node,
                format!(
                    "bad path data at line {line} column {column} of its d attribute: {}",
                    e.message
                ),
            )
        })
    }
}

/// Reads an SVG crease pattern. `file` names the file in errors and warnings.
///
/// Every segment becomes an edge; endpoints that are bit-for-bit equal are shared, nothing
/// else is merged (that is crease-mesh's work). Coordinates are user units with y flipped.
pub fn read_svg(text: &str, file: &str, options: &SvgReadOptions) -> Result<CreasePattern> {
    let tree = parse_tree(text, file)?;
    let rules = collect_css(&tree);
    let mut reader = Reader {
        file,
        options,
        rules,
        vertices: Vec::new(),
        vertex_index: HashMap::new(),
        edges: Vec::new(),
        stages: Vec::new(),
        ignored_colors: BTreeMap::new(),
        ignored_elements: BTreeMap::new(),
        rank: Vec::new(),
        edge_rank: Vec::new(),
        elements: 0,
    };
    let top = Inherited {
        transform: IDENTITY,
        stroke: None,
        stroke_opacity: 1.0,
        opacity: 1.0,
        stage: None,
    };
    reader.walk(&tree, top)?;
    let mut cp = CreasePattern {
        dimension: 2,
        frame_classes: vec!["creasePattern".into()],
        frame_attributes: vec!["2D".into()],
        ..CreasePattern::default()
    };
    if let Some(vb) = tree.root().attr("viewBox") {
        if let Some(n) = parse_numbers(vb).filter(|n| n.len() == 4) {
            cp.view_box = Some([n[0], n[1], n[2], n[3]]);
        } else {
            cp.warnings.push(format!(
                "{file}: viewBox {vb:?} is not four numbers; ignored"
            ));
        }
    }
    if !reader.ignored_colors.is_empty() {
        let total: usize = reader.ignored_colors.values().sum();
        let list: Vec<String> = reader
            .ignored_colors
            .iter()
            .map(|(c, n)| format!("{c} ×{n}"))
            .collect();
        cp.warnings.push(format!(
            "{file}: ignored {total} element(s) whose stroke is not a crease colour: {}",
            list.join(", ")
        ));
    }
    if !reader.ignored_elements.is_empty() {
        let total: usize = reader.ignored_elements.values().sum();
        let list: Vec<String> = reader
            .ignored_elements
            .iter()
            .map(|(c, n)| format!("{c} ×{n}"))
            .collect();
        cp.warnings.push(format!(
            "{file}: ignored {total} element(s) that carry no creases: {}",
            list.join(", ")
        ));
    }
    if reader.vertices.is_empty() {
        return Err(Error::invalid(
            file,
            "no crease lines found: no line, path, polyline, polygon, rect, circle or ellipse has a crease colour (see METHOD.md §7)",
        ));
    }
    cp.vertices = reader.vertices;
    cp.edges = reader.edges;
    cp.vertex_import_rank = reader.rank;
    cp.edge_import_rank = reader.edge_rank;
    if reader.stages.iter().any(Option::is_some) {
        crate::origami_fields::check_stages(&reader.stages, "data-stage", file)?;
        cp.edge_fold_stage = reader.stages;
    }
    Ok(cp)
}
