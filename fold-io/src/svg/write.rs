//! Writing a crease pattern as SVG, in the colour conventions it is read with.

use crate::pattern::{Assignment, CreasePattern};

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
/// y flipped back to SVG's downward axis, viewBox fitted, an edge's fold stage as
/// `data-stage`. Reading it back gives the same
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
    for (i, e) in cp.edges.iter().enumerate() {
        let p = cp.vertices[e.vertices[0]];
        let q = cp.vertices[e.vertices[1]];
        let opacity = match e.assignment {
            Assignment::Mountain | Assignment::Valley => {
                e.fold_angle.map_or(1.0, |a| (a.abs() / 180.0).min(1.0))
            }
            _ => 1.0,
        };
        let fy = |y: f64| if y == 0.0 { 0.0 } else { -y };
        let stage = match cp.edge_fold_stage.get(i).copied().flatten() {
            Some(k) => format!(" data-stage=\"{k}\""),
            None => String::new(),
        };
        s.push_str(&format!(
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-opacity=\"{}\" stroke-width=\"{width}\" fill=\"none\"{stage}/>\n",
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
