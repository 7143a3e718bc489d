//! Stroke colours → edge types, as Origami Simulator reads them (METHOD.md §7).

use crate::pattern::Assignment;

/// Parses a CSS colour as Origami Simulator's table knows it: `#rgb`, `#rrggbb` (any case),
/// `rgb(r, g, b)` with optional spaces (integers 0–255 or percentages) and the names of
/// METHOD.md §7 (`green` is the cut colour there, pure `#00ff00`). Returns `None` for
/// anything else (including `none`).
pub fn parse_color(s: &str) -> Option<[u8; 3]> {
    let s: String = s
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect::<String>()
        .to_ascii_lowercase();
    if let Some(hex) = s.strip_prefix('#') {
        let digits: Vec<u8> = hex
            .chars()
            .map(|c| c.to_digit(16).map(|d| d as u8))
            .collect::<Option<Vec<u8>>>()?;
        return match digits.len() {
            3 => Some([digits[0] * 17, digits[1] * 17, digits[2] * 17]),
            6 => Some([
                digits[0] * 16 + digits[1],
                digits[2] * 16 + digits[3],
                digits[4] * 16 + digits[5],
            ]),
            _ => None,
        };
    }
    if let Some(inner) = s.strip_prefix("rgb(").and_then(|r| r.strip_suffix(')')) {
        let parts: Vec<&str> = inner.split(',').collect();
        if parts.len() != 3 {
            return None;
        }
        let mut rgb = [0u8; 3];
        for (k, p) in parts.iter().enumerate() {
            let v = if let Some(pc) = p.strip_suffix('%') {
                pc.parse::<f64>().ok()? * 2.55
            } else {
                p.parse::<f64>().ok()?
            };
            if !(0.0..=255.0).contains(&v) {
                return None;
            }
            rgb[k] = v.round() as u8;
        }
        return Some(rgb);
    }
    Some(match s.as_str() {
        "black" => [0, 0, 0],
        "red" => [255, 0, 0],
        "blue" => [0, 0, 255],
        "green" | "lime" => [0, 255, 0],
        "yellow" => [255, 255, 0],
        "magenta" | "fuchsia" => [255, 0, 255],
        _ => return None,
    })
}

/// The edge type of an exact stroke colour: black border, red mountain, blue valley, green
/// cut, yellow facet (`F`), magenta undriven (`U`); `None` for any other colour.
pub fn stroke_assignment(rgb: [u8; 3]) -> Option<Assignment> {
    Some(match rgb {
        [0, 0, 0] => Assignment::Border,
        [255, 0, 0] => Assignment::Mountain,
        [0, 0, 255] => Assignment::Valley,
        [0, 255, 0] => Assignment::Cut,
        [255, 255, 0] => Assignment::Flat,
        [255, 0, 255] => Assignment::Unassigned,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_of_the_table() {
        for (s, a) in [
            ("#000000", Assignment::Border),
            ("#000", Assignment::Border),
            ("Black", Assignment::Border),
            ("rgb(0, 0, 0)", Assignment::Border),
            ("#FF0000", Assignment::Mountain),
            ("#f00", Assignment::Mountain),
            ("RED", Assignment::Mountain),
            ("rgb( 255 ,0,0 )", Assignment::Mountain),
            ("#0000ff", Assignment::Valley),
            ("#00F", Assignment::Valley),
            ("blue", Assignment::Valley),
            ("rgb(0,0,255)", Assignment::Valley),
            ("#00ff00", Assignment::Cut),
            ("#0f0", Assignment::Cut),
            ("green", Assignment::Cut),
            ("rgb(0,255,0)", Assignment::Cut),
            ("#ffff00", Assignment::Flat),
            ("#ff0", Assignment::Flat),
            ("yellow", Assignment::Flat),
            ("#ff00ff", Assignment::Unassigned),
            ("#F0F", Assignment::Unassigned),
            ("magenta", Assignment::Unassigned),
        ] {
            assert_eq!(parse_color(s).and_then(stroke_assignment), Some(a), "{s}");
        }
        for s in ["none", "#808080", "#12345", "rgb(1,2)", "orange", "#fe0000"] {
            assert_eq!(parse_color(s).and_then(stroke_assignment), None, "{s}");
        }
    }
}
