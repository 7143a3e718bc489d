//! SVG crease patterns: reading (xml-rs for the XML, lyon for path data) and writing.

use crate::color::{parse_color, stroke_assignment};
use crate::error::{Error, Result};
use crate::pattern::{Assignment, CreasePattern, Edge};
use std::collections::{BTreeMap, HashMap};
use xml::reader::{EventReader, ParserConfig, XmlEvent};

/// Options for [`read_svg`].
#[derive(Clone, Debug, PartialEq)]
pub struct SvgReadOptions {
    /// Largest distance, in user units before transforms, between a curve (path curves and
    /// arcs, circles, ellipses) and the line segments that replace it. Default 0.2.
    pub curve_tolerance: f64,
    /// Refuse files with more segments than this (bounded memory on hostile input).
    /// Default 2,000,000.
    pub max_segments: usize,
}

impl SvgReadOptions {
    /// The defaults.
    pub const DEFAULT: SvgReadOptions = SvgReadOptions {
        curve_tolerance: 0.2,
        max_segments: 2_000_000,
    };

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

struct Node {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Node>,
    text: String,
    line: usize,
    column: usize,
}

impl Node {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

fn parse_tree(text: &str, file: &str) -> Result<Node> {
    // Refuse entity declarations before the XML parser sees them: no expansion, ever.
    if let Some(pos) = text.find("<!ENTITY") {
        let (line, column) = line_col(text, pos);
        return Err(Error::Syntax {
            file: file.into(),
            line,
            column,
            message: "DOCTYPE with entity declarations refused (entities are never expanded)"
                .into(),
        });
    }
    let config = ParserConfig::new()
        .trim_whitespace(false)
        .cdata_to_characters(true)
        .ignore_comments(true);
    let mut reader = EventReader::new_with_config(text.as_bytes(), config);
    let mut stack: Vec<Node> = vec![Node {
        name: "#document".into(),
        attrs: Vec::new(),
        children: Vec::new(),
        text: String::new(),
        line: 1,
        column: 1,
    }];
    loop {
        let ev = reader.next().map_err(|e| {
            let p = xml::common::Position::position(&e);
            Error::Syntax {
                file: file.into(),
                line: p.row as usize + 1,
                column: p.column as usize + 1,
                message: format!("malformed XML: {}", e.msg()),
            }
        })?;
        let pos = xml::common::Position::position(&reader);
        match ev {
            XmlEvent::StartElement {
                name, attributes, ..
            } => {
                let is_svg_ns = name
                    .namespace
                    .as_deref()
                    .is_none_or(|ns| ns == "http://www.w3.org/2000/svg");
                let local = if is_svg_ns {
                    name.local_name.clone()
                } else {
                    format!("{{foreign}}{}", name.local_name)
                };
                stack.push(Node {
                    name: local,
                    attrs: attributes
                        .into_iter()
                        .filter(|a| {
                            a.name.namespace.is_none()
                                || a.name.namespace.as_deref() == Some("http://www.w3.org/2000/svg")
                        })
                        .map(|a| (a.name.local_name, a.value))
                        .collect(),
                    children: Vec::new(),
                    text: String::new(),
                    line: pos.row as usize + 1,
                    column: pos.column as usize + 1,
                });
            }
            XmlEvent::EndElement { .. } => {
                let node = stack.pop().expect("xml-rs balances elements");
                stack
                    .last_mut()
                    .expect("document node stays")
                    .children
                    .push(node);
            }
            XmlEvent::Characters(s) | XmlEvent::CData(s) | XmlEvent::Whitespace(s) => {
                if let Some(top) = stack.last_mut() {
                    top.text.push_str(&s);
                }
            }
            XmlEvent::EndDocument => break,
            _ => {}
        }
    }
    let mut doc = stack.pop().expect("document node");
    match doc.children.iter().position(|c| c.name == "svg") {
        Some(i) => Ok(doc.children.swap_remove(i)),
        None => Err(Error::invalid(file, "no <svg> root element")),
    }
}

fn line_col(text: &str, byte: usize) -> (usize, usize) {
    let before = &text[..byte];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

// ---------------------------------------------------------------- CSS

#[derive(Clone, Debug)]
enum Selector {
    Element(String),
    Class(String),
    Id(String),
    ElementClass(String, String),
}

impl Selector {
    fn specificity(&self) -> u32 {
        match self {
            Selector::Element(_) => 1,
            Selector::Class(_) => 10,
            Selector::ElementClass(..) => 11,
            Selector::Id(_) => 100,
        }
    }

    fn matches(&self, node: &Node) -> bool {
        let has_class = |c: &str| {
            node.attr("class")
                .is_some_and(|cl| cl.split_whitespace().any(|x| x == c))
        };
        match self {
            Selector::Element(e) => node.name == *e,
            Selector::Class(c) => has_class(c),
            Selector::Id(i) => node.attr("id") == Some(i.as_str()),
            Selector::ElementClass(e, c) => node.name == *e && has_class(c),
        }
    }
}

struct Rule {
    selector: Selector,
    order: usize,
    decls: Vec<(String, String)>,
}

fn parse_decls(s: &str) -> Vec<(String, String)> {
    s.split(';')
        .filter_map(|d| {
            let (k, v) = d.split_once(':')?;
            let v = v.trim().trim_end_matches("!important").trim();
            Some((k.trim().to_ascii_lowercase(), v.to_string()))
        })
        .filter(|(k, _)| !k.is_empty())
        .collect()
}

fn parse_css(css: &str, rules: &mut Vec<Rule>) {
    // Strip comments.
    let mut text = String::new();
    let mut rest = css;
    while let Some(i) = rest.find("/*") {
        text.push_str(&rest[..i]);
        rest = rest[i + 2..]
            .find("*/")
            .map_or("", |j| &rest[i + 2 + j + 2..]);
    }
    text.push_str(rest);
    let mut rest = text.as_str();
    while let Some(open) = rest.find('{') {
        let Some(close) = rest[open..].find('}') else {
            break;
        };
        let selectors = &rest[..open];
        let body = &rest[open + 1..open + close];
        rest = &rest[open + close + 1..];
        if selectors.trim_start().starts_with('@') {
            continue;
        }
        let decls = parse_decls(body);
        for sel in selectors.split(',') {
            let sel = sel.trim();
            let selector = if let Some(c) = sel.strip_prefix('.') {
                Selector::Class(c.to_string())
            } else if let Some(i) = sel.strip_prefix('#') {
                Selector::Id(i.to_string())
            } else if let Some((e, c)) = sel.split_once('.') {
                Selector::ElementClass(e.to_string(), c.to_string())
            } else if !sel.is_empty() && sel.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
            {
                Selector::Element(sel.to_string())
            } else {
                continue;
            };
            let order = rules.len();
            rules.push(Rule {
                selector,
                order,
                decls: decls.clone(),
            });
        }
    }
}

fn collect_css(node: &Node, rules: &mut Vec<Rule>) {
    if node.name == "style" {
        parse_css(&node.text, rules);
    }
    for c in &node.children {
        collect_css(c, rules);
    }
}

// ---------------------------------------------------------------- transforms

/// 2D affine transform `[a, b, c, d, e, f]` as SVG's `matrix(a b c d e f)`:
/// x' = a x + c y + e, y' = b x + d y + f.
type Affine = [f64; 6];
const IDENTITY: Affine = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];

fn mul(m: &Affine, n: &Affine) -> Affine {
    [
        m[0] * n[0] + m[2] * n[1],
        m[1] * n[0] + m[3] * n[1],
        m[0] * n[2] + m[2] * n[3],
        m[1] * n[2] + m[3] * n[3],
        m[0] * n[4] + m[2] * n[5] + m[4],
        m[1] * n[4] + m[3] * n[5] + m[5],
    ]
}

fn apply(m: &Affine, p: [f64; 2]) -> [f64; 2] {
    [
        m[0] * p[0] + m[2] * p[1] + m[4],
        m[1] * p[0] + m[3] * p[1] + m[5],
    ]
}

fn parse_numbers(s: &str) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let flush = |cur: &mut String, out: &mut Vec<f64>| -> Option<()> {
        if !cur.is_empty() {
            out.push(cur.parse::<f64>().ok().filter(|x| x.is_finite())?);
            cur.clear();
        }
        Some(())
    };
    let chars: Vec<char> = s.chars().collect();
    for (i, &ch) in chars.iter().enumerate() {
        if ch.is_whitespace() || ch == ',' {
            flush(&mut cur, &mut out)?;
        } else {
            // A sign (not an exponent's) or a second decimal point starts a new number.
            let sign =
                (ch == '-' || ch == '+') && !cur.is_empty() && !matches!(chars[i - 1], 'e' | 'E');
            let point = ch == '.' && cur.contains('.') && !cur.contains(['e', 'E']);
            if sign || point {
                flush(&mut cur, &mut out)?;
            }
            cur.push(ch);
        }
    }
    flush(&mut cur, &mut out)?;
    Some(out)
}

fn parse_transform(s: &str) -> std::result::Result<Affine, String> {
    let mut m = IDENTITY;
    let mut rest = s.trim();
    while !rest.is_empty() {
        let rest_trim = rest.trim_start_matches(|c: char| c.is_whitespace() || c == ',');
        if rest_trim.is_empty() {
            break;
        }
        let open = rest_trim
            .find('(')
            .ok_or_else(|| format!("transform {s:?}: expected '(' after a function name"))?;
        let close = rest_trim
            .find(')')
            .ok_or_else(|| format!("transform {s:?}: missing ')'"))?;
        let name = rest_trim[..open].trim();
        let args = parse_numbers(&rest_trim[open + 1..close])
            .ok_or_else(|| format!("transform {s:?}: bad number in {name}()"))?;
        let bad = || format!("transform {s:?}: {name}() takes other arguments than {args:?}");
        let t: Affine = match (name, args.len()) {
            ("matrix", 6) => [args[0], args[1], args[2], args[3], args[4], args[5]],
            ("translate", 1) => [1.0, 0.0, 0.0, 1.0, args[0], 0.0],
            ("translate", 2) => [1.0, 0.0, 0.0, 1.0, args[0], args[1]],
            ("scale", 1) => [args[0], 0.0, 0.0, args[0], 0.0, 0.0],
            ("scale", 2) => [args[0], 0.0, 0.0, args[1], 0.0, 0.0],
            ("rotate", 1) | ("rotate", 3) => {
                let (sn, cs) = args[0].to_radians().sin_cos();
                let r = [cs, sn, -sn, cs, 0.0, 0.0];
                if args.len() == 3 {
                    let (cx, cy) = (args[1], args[2]);
                    mul(
                        &mul(&[1.0, 0.0, 0.0, 1.0, cx, cy], &r),
                        &[1.0, 0.0, 0.0, 1.0, -cx, -cy],
                    )
                } else {
                    r
                }
            }
            ("skewX", 1) => [1.0, 0.0, args[0].to_radians().tan(), 1.0, 0.0, 0.0],
            ("skewY", 1) => [1.0, args[0].to_radians().tan(), 0.0, 1.0, 0.0, 0.0],
            ("matrix" | "translate" | "scale" | "rotate" | "skewX" | "skewY", _) => {
                return Err(bad())
            }
            _ => return Err(format!("transform {s:?}: unknown function {name:?}")),
        };
        m = mul(&m, &t);
        rest = &rest_trim[close + 1..];
    }
    Ok(m)
}

// ---------------------------------------------------------------- walking

#[derive(Clone)]
struct Inherited {
    transform: Affine,
    stroke: Option<String>,
    stroke_opacity: f64,
    opacity: f64,
}

struct Reader<'a> {
    file: &'a str,
    options: &'a SvgReadOptions,
    rules: Vec<Rule>,
    vertices: Vec<[f64; 3]>,
    vertex_index: HashMap<(u64, u64), usize>,
    edges: Vec<Edge>,
    ignored_colors: BTreeMap<String, usize>,
    ignored_elements: BTreeMap<String, usize>,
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

    fn add_vertex(&mut self, p: [f64; 2]) -> usize {
        // SVG's y axis points down; flip it so faces read counter-clockwise from +z.
        let q = [p[0], if p[1] == 0.0 { 0.0 } else { -p[1] }];
        let key = (q[0].to_bits(), q[1].to_bits());
        if let Some(&i) = self.vertex_index.get(&key) {
            return i;
        }
        self.vertices.push([q[0], q[1], 0.0]);
        self.vertex_index.insert(key, self.vertices.len() - 1);
        self.vertices.len() - 1
    }

    fn walk(&mut self, node: &Node, parent: &Inherited) -> Result<()> {
        let name = node.name.as_str();
        if name.starts_with("{foreign}") {
            return Ok(());
        }
        if matches!(
            name,
            "defs" | "symbol" | "clipPath" | "mask" | "marker" | "pattern"
        ) {
            return Ok(());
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
            return Ok(());
        }
        if GEOMETRY.contains(&name) {
            return self.geometry(node, &inh);
        }
        if !STRUCTURAL.contains(&name) {
            *self
                .ignored_elements
                .entry(format!("<{name}>"))
                .or_default() += 1;
            return Ok(());
        }
        for c in &node.children {
            self.walk(c, &inh)?;
        }
        Ok(())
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
        let polylines = self.polylines(node)?;
        for pl in polylines {
            let pts: Vec<[f64; 2]> = pl.iter().map(|p| apply(&inh.transform, *p)).collect();
            if pts.iter().flatten().any(|x| !x.is_finite()) {
                return Err(self.err(
                    node,
                    "a coordinate overflows to infinity after the transforms".into(),
                ));
            }
            for w in pts.windows(2) {
                let a = self.add_vertex(w[0]);
                let b = self.add_vertex(w[1]);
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
            }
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
        crate::path_data::parse_path(d, tol).map_err(|e| {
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
    let root = parse_tree(text, file)?;
    let mut rules = Vec::new();
    collect_css(&root, &mut rules);
    let mut reader = Reader {
        file,
        options,
        rules,
        vertices: Vec::new(),
        vertex_index: HashMap::new(),
        edges: Vec::new(),
        ignored_colors: BTreeMap::new(),
        ignored_elements: BTreeMap::new(),
    };
    let top = Inherited {
        transform: IDENTITY,
        stroke: None,
        stroke_opacity: 1.0,
        opacity: 1.0,
    };
    reader.walk(&root, &top)?;
    let mut cp = CreasePattern {
        dimension: 2,
        frame_classes: vec!["creasePattern".into()],
        frame_attributes: vec!["2D".into()],
        ..CreasePattern::default()
    };
    if let Some(vb) = root.attr("viewBox") {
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
    Ok(cp)
}

/// Options for [`write_svg`].
#[derive(Clone, Debug, PartialEq)]
pub struct SvgWriteOptions {
    /// Stroke width in user units. Default: 0.3 % of the larger side of the pattern.
    pub stroke_width: Option<f64>,
    /// Margin around the pattern, as a fraction of its larger side. Default 0.02.
    pub margin: f64,
}

impl SvgWriteOptions {
    /// The defaults.
    pub const DEFAULT: SvgWriteOptions = SvgWriteOptions {
        stroke_width: None,
        margin: 0.02,
    };
}

impl Default for SvgWriteOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn stroke_of(a: Assignment) -> &'static str {
    match a {
        Assignment::Border => "#000000",
        Assignment::Mountain => "#ff0000",
        Assignment::Valley => "#0000ff",
        Assignment::Cut => "#00ff00",
        Assignment::Flat | Assignment::Join => "#ffff00",
        Assignment::Unassigned => "#ff00ff",
    }
}

/// Writes the crease pattern (x, y of each vertex; z is ignored) as SVG: one `<line>` per
/// edge, stroke colour by type, `stroke-opacity` = |angle| / 180 for mountain and valley,
/// y flipped back to SVG's downward axis, viewBox fitted. Reading it back gives the same
/// pattern (join edges come back as flat, the colour they share).
pub fn write_svg(cp: &CreasePattern, options: &SvgWriteOptions) -> String {
    let (lo, hi) = cp.bounding_box().unwrap_or(([0.0; 3], [1.0; 3]));
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let m = options.margin * size;
    let width = options.stroke_width.unwrap_or(0.003 * size);
    let (x0, y0) = (lo[0] - m, -hi[1] - m);
    let (w, h) = (hi[0] - lo[0] + 2.0 * m, hi[1] - lo[1] + 2.0 * m);
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" viewBox=\"{x0} {y0} {w} {h}\" width=\"{w}\" height=\"{h}\">\n"
    );
    for e in &cp.edges {
        let p = cp.vertices[e.vertices[0]];
        let q = cp.vertices[e.vertices[1]];
        let opacity = match e.assignment {
            Assignment::Mountain | Assignment::Valley => {
                e.fold_angle.map_or(1.0, |a| (a.abs() / 180.0).min(1.0))
            }
            _ => 1.0,
        };
        let fy = |y: f64| if y == 0.0 { 0.0 } else { -y };
        s.push_str(&format!(
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-opacity=\"{}\" stroke-width=\"{width}\" fill=\"none\"/>\n",
            p[0],
            fy(p[1]),
            q[0],
            fy(q[1]),
            stroke_of(e.assignment),
            opacity
        ));
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_composition() {
        let t = parse_transform("translate(10 20) rotate(90) scale(2, 3)").unwrap();
        let p = apply(&t, [1.0, 1.0]);
        // scale → (2, 3); rotate 90° → (−3, 2); translate → (7, 22).
        assert!(
            (p[0] - 7.0).abs() < 1e-12 && (p[1] - 22.0).abs() < 1e-12,
            "{p:?}"
        );
        let t = parse_transform("rotate(90 5 5)").unwrap();
        let p = apply(&t, [5.0, 5.0]);
        assert!((p[0] - 5.0).abs() < 1e-12 && (p[1] - 5.0).abs() < 1e-12);
        let t = parse_transform("skewX(45)").unwrap();
        let p = apply(&t, [0.0, 2.0]);
        assert!((p[0] - 2.0).abs() < 1e-12);
        let t = parse_transform("skewY(45)").unwrap();
        let p = apply(&t, [2.0, 0.0]);
        assert!((p[1] - 2.0).abs() < 1e-12);
        assert!(parse_transform("wobble(3)").is_err());
        assert!(parse_transform("scale(1 2 3)").is_err());
    }

    #[test]
    fn numbers_in_compact_syntax() {
        assert_eq!(
            parse_numbers("1-2.5.5,3e-1 4").unwrap(),
            vec![1.0, -2.5, 0.5, 0.3, 4.0]
        );
        assert!(parse_numbers("1 x").is_none());
    }
}
