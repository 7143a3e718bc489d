//! SVG path data (`d` attributes) in `f64`: every command, absolute and relative, with
//! curves and arcs flattened by lyon_geom to a tolerance; or walked as Origami Simulator
//! walks it ([`parse_path_as_app`]).

use lyon_geom::{
    point, vector, Angle, ArcFlags, CubicBezierSegment, LineSegment, Point, QuadraticBezierSegment,
    SvgArc,
};

/// A parse error at a byte offset of the `d` text.
#[derive(Debug, PartialEq)]
pub(crate) struct PathError {
    pub offset: usize,
    pub message: String,
}

struct Cursor<'a> {
    s: &'a [u8],
    i: usize,
}

impl Cursor<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.s.len()
            && (self.s[self.i].is_ascii_whitespace() || self.s[self.i] == b',')
        {
            self.i += 1;
        }
    }

    fn at_number(&mut self) -> bool {
        self.skip_ws();
        self.i < self.s.len() && matches!(self.s[self.i], b'0'..=b'9' | b'-' | b'+' | b'.')
    }

    /// The next command letter (an implicit repeat of `previous` where numbers follow, a
    /// line-to after a move-to), or `None` at the end; the first must be a move-to.
    fn command(&mut self, previous: Option<u8>) -> Result<Option<u8>, PathError> {
        self.skip_ws();
        if self.i >= self.s.len() {
            return Ok(None);
        }
        let ch = self.s[self.i];
        let this = if ch.is_ascii_alphabetic() {
            self.i += 1;
            ch
        } else {
            match previous {
                None => {
                    return Err(self.error(format!(
                        "path data must start with a move-to (M or m), found {:?}",
                        ch as char
                    )))
                }
                Some(b'M') => b'L',
                Some(b'm') => b'l',
                Some(b'Z' | b'z') => return Err(self.error("numbers after a close-path (Z)")),
                Some(k) => k,
            }
        };
        if previous.is_none() && !matches!(this, b'M' | b'm') {
            return Err(PathError {
                offset: self.i - 1,
                message: format!(
                    "path data must start with a move-to (M or m), found {:?}",
                    this as char
                ),
            });
        }
        Ok(Some(this))
    }

    fn error(&self, message: impl Into<String>) -> PathError {
        PathError {
            offset: self.i,
            message: message.into(),
        }
    }

    fn number(&mut self) -> Result<f64, PathError> {
        self.skip_ws();
        let start = self.i;
        let s = self.s;
        let mut j = self.i;
        if j < s.len() && matches!(s[j], b'-' | b'+') {
            j += 1;
        }
        let mut digits = 0;
        while j < s.len() && s[j].is_ascii_digit() {
            j += 1;
            digits += 1;
        }
        if j < s.len() && s[j] == b'.' {
            j += 1;
            while j < s.len() && s[j].is_ascii_digit() {
                j += 1;
                digits += 1;
            }
        }
        if digits > 0 && j < s.len() && matches!(s[j], b'e' | b'E') {
            let mut k = j + 1;
            if k < s.len() && matches!(s[k], b'-' | b'+') {
                k += 1;
            }
            if k < s.len() && s[k].is_ascii_digit() {
                while k < s.len() && s[k].is_ascii_digit() {
                    k += 1;
                }
                j = k;
            }
        }
        let text = std::str::from_utf8(&s[start..j]).unwrap_or("");
        match text.parse::<f64>() {
            Ok(x) if digits > 0 && x.is_finite() => {
                self.i = j;
                Ok(x)
            }
            _ => {
                let found = s
                    .get(start)
                    .map_or("end of data".to_string(), |c| format!("{:?}", *c as char));
                Err(self.error(format!("expected a number, found {found}")))
            }
        }
    }

    fn flag(&mut self) -> Result<bool, PathError> {
        self.skip_ws();
        match self.s.get(self.i) {
            Some(b'0') => {
                self.i += 1;
                Ok(false)
            }
            Some(b'1') => {
                self.i += 1;
                Ok(true)
            }
            _ => Err(self.error("expected an arc flag (0 or 1)")),
        }
    }

    fn point(&mut self) -> Result<Point<f64>, PathError> {
        let x = self.number()?;
        let y = self.number()?;
        Ok(point(x, y))
    }
}

/// Parses path data into polylines (a closed subpath repeats its first point), flattening
/// curves so that no point of a curve is farther than `tolerance` from its polyline.
pub(crate) fn parse_path(d: &str, tolerance: f64) -> Result<Vec<Vec<[f64; 2]>>, PathError> {
    let mut c = Cursor {
        s: d.as_bytes(),
        i: 0,
    };
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut cur: Vec<[f64; 2]> = Vec::new();
    let mut pos = point(0.0, 0.0);
    let mut start = pos;
    let mut last_cubic_ctrl: Option<Point<f64>> = None;
    let mut last_quad_ctrl: Option<Point<f64>> = None;
    let mut cmd: Option<u8> = None;
    let p = |q: Point<f64>| [q.x, q.y];

    fn finish(cur: &mut Vec<[f64; 2]>, out: &mut Vec<Vec<[f64; 2]>>) {
        if cur.len() > 1 {
            out.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    }

    while let Some(this) = c.command(cmd)? {
        let rel = this.is_ascii_lowercase();
        let base = if rel { pos } else { point(0.0, 0.0) };
        let abs = |q: Point<f64>| {
            if rel {
                point(base.x + q.x, base.y + q.y)
            } else {
                q
            }
        };
        let mut next_cubic = None;
        let mut next_quad = None;
        match this.to_ascii_uppercase() {
            b'M' => {
                finish(&mut cur, &mut out);
                pos = abs(c.point()?);
                start = pos;
                cur.push(p(pos));
            }
            b'L' => {
                pos = abs(c.point()?);
                cur.push(p(pos));
            }
            b'H' => {
                let x = c.number()?;
                pos = point(if rel { pos.x + x } else { x }, pos.y);
                cur.push(p(pos));
            }
            b'V' => {
                let y = c.number()?;
                pos = point(pos.x, if rel { pos.y + y } else { y });
                cur.push(p(pos));
            }
            b'Z' => {
                if cur.last() != Some(&p(start)) {
                    cur.push(p(start));
                }
                finish(&mut cur, &mut out);
                pos = start;
                cur.push(p(pos));
            }
            b'C' | b'S' => {
                let ctrl1 = if this.eq_ignore_ascii_case(&b'C') {
                    abs(c.point()?)
                } else {
                    last_cubic_ctrl.map_or(pos, |k| point(2.0 * pos.x - k.x, 2.0 * pos.y - k.y))
                };
                let ctrl2 = abs(c.point()?);
                let to = abs(c.point()?);
                CubicBezierSegment {
                    from: pos,
                    ctrl1,
                    ctrl2,
                    to,
                }
                .for_each_flattened(tolerance, &mut |l: &LineSegment<f64>| cur.push(p(l.to)));
                next_cubic = Some(ctrl2);
                pos = to;
            }
            b'Q' | b'T' => {
                let ctrl = if this.eq_ignore_ascii_case(&b'Q') {
                    abs(c.point()?)
                } else {
                    last_quad_ctrl.map_or(pos, |k| point(2.0 * pos.x - k.x, 2.0 * pos.y - k.y))
                };
                let to = abs(c.point()?);
                QuadraticBezierSegment {
                    from: pos,
                    ctrl,
                    to,
                }
                .for_each_flattened(tolerance, &mut |l: &LineSegment<f64>| cur.push(p(l.to)));
                next_quad = Some(ctrl);
                pos = to;
            }
            b'A' => {
                let rx = c.number()?.abs();
                let ry = c.number()?.abs();
                let rot = c.number()?;
                let large_arc = c.flag()?;
                let sweep = c.flag()?;
                let to = abs(c.point()?);
                let arc = SvgArc {
                    from: pos,
                    to,
                    radii: vector(rx, ry),
                    x_rotation: Angle::degrees(rot),
                    flags: ArcFlags { large_arc, sweep },
                };
                if arc.is_straight_line() {
                    cur.push(p(to));
                } else {
                    arc.for_each_flattened(tolerance, &mut |l: &LineSegment<f64>| {
                        cur.push(p(l.to))
                    });
                    // Land exactly on the endpoint the data names.
                    if let Some(last) = cur.last_mut() {
                        *last = p(to);
                    }
                }
                pos = to;
            }
            other => {
                return Err(PathError {
                    offset: c.i - 1,
                    message: format!("unknown path command {:?}", other as char),
                })
            }
        }
        last_cubic_ctrl = next_cubic;
        last_quad_ctrl = next_quad;
        cmd = Some(this);
        if matches!(this, b'Z' | b'z') && c.at_number() {
            return Err(c.error("numbers after a close-path (Z)"));
        }
    }
    finish(&mut cur, &mut out);
    Ok(out)
}

/// Path data as Origami Simulator reads it: moves and straight lines only. Curves and arcs
/// give no point and no segment (their numbers are read and dropped); a relative command
/// is taken from the last point kept, also after a curve or a close-path (the app does not
/// return to the subpath's start there); a close-path adds the segment back to the start
/// of its subpath. Chains as for [`parse_path`], and also a move-to followed by no line
/// (a lone point: the app still meets it, and it can decide its cluster's place in the
/// app's vertex order).
pub(crate) fn parse_path_as_app(d: &str) -> Result<Vec<Vec<[f64; 2]>>, PathError> {
    let mut c = Cursor {
        s: d.as_bytes(),
        i: 0,
    };
    let mut out: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut cur: Vec<[f64; 2]> = Vec::new();
    let mut last: Option<[f64; 2]> = None;
    let mut start: Option<[f64; 2]> = None;
    let mut cmd: Option<u8> = None;
    let finish = |cur: &mut Vec<[f64; 2]>, out: &mut Vec<Vec<[f64; 2]>>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    while let Some(this) = c.command(cmd)? {
        let first = cmd.is_none();
        // Relative to the last point kept (a first `m` is absolute).
        let rel = this.is_ascii_lowercase() && !first;
        let from = last.unwrap_or([0.0, 0.0]);
        let at = |x: f64, y: f64| {
            if rel {
                [from[0] + x, from[1] + y]
            } else {
                [x, y]
            }
        };
        match this.to_ascii_uppercase() {
            b'M' => {
                let q = c.point()?;
                let q = at(q.x, q.y);
                finish(&mut cur, &mut out);
                cur.push(q);
                last = Some(q);
                start = Some(q);
            }
            b'L' | b'H' | b'V' => {
                let q = match this.to_ascii_uppercase() {
                    b'L' => {
                        let q = c.point()?;
                        at(q.x, q.y)
                    }
                    b'H' => {
                        let x = c.number()?;
                        [if rel { from[0] + x } else { x }, from[1]]
                    }
                    _ => {
                        let y = c.number()?;
                        [from[0], if rel { from[1] + y } else { y }]
                    }
                };
                if cur.is_empty() {
                    cur.push(from);
                }
                cur.push(q);
                last = Some(q);
            }
            b'Z' => {
                if let (Some(s), Some(l)) = (start.take(), last) {
                    if cur.is_empty() {
                        cur.push(l);
                    }
                    cur.push(s);
                    finish(&mut cur, &mut out);
                    // The next segment starts where the app's last point is: before the Z.
                    cur.push(l);
                }
            }
            b'C' => (0..3).try_for_each(|_| c.point().map(drop))?,
            b'S' | b'Q' => (0..2).try_for_each(|_| c.point().map(drop))?,
            b'T' => c.point().map(drop)?,
            b'A' => {
                c.number()?;
                c.number()?;
                c.number()?;
                c.flag()?;
                c.flag()?;
                c.point()?;
            }
            other => {
                return Err(PathError {
                    offset: c.i - 1,
                    message: format!("unknown path command {:?}", other as char),
                })
            }
        }
        cmd = Some(this);
        if matches!(this, b'Z' | b'z') && c.at_number() {
            return Err(c.error("numbers after a close-path (Z)"));
        }
    }
    finish(&mut cur, &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_app_s_walk_drops_curves_and_stays_at_the_last_point() {
        // A curve gives nothing, and the relative line after it starts from (10, 0), the
        // last point kept; after the Z the next relative line also starts there.
        let d = "M0,0 L10,0 c5,5 10,5 10,0 l0,10 Z l5,0";
        let got = parse_path_as_app(d).unwrap();
        assert_eq!(
            got,
            vec![
                vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 0.0]],
                vec![[10.0, 10.0], [15.0, 10.0]],
            ]
        );
        // A move-to and a curve only: the lone point the app meets.
        assert_eq!(
            parse_path_as_app("M3,4 c1,1 2,2 3,0").unwrap(),
            vec![vec![[3.0, 4.0]]]
        );
        // Without curves, the same chains as the standard walk.
        let plain = "M1,2 3,4 h5 v-2 z";
        assert_eq!(
            parse_path_as_app(plain).unwrap()[0],
            parse_path(plain, 0.1).unwrap()[0]
        );
        assert_eq!(
            parse_path_as_app(plain).unwrap().len(),
            2,
            "and the point after the Z"
        );
        assert!(parse_path_as_app("L1,2").is_err());
    }

    #[test]
    fn lines_absolute_relative_and_implicit() {
        let pl = parse_path("M10,10 h5 v5 H10 z m1 1 2 0 l0 2", 0.1).unwrap();
        assert_eq!(
            pl[0],
            vec![
                [10.0, 10.0],
                [15.0, 10.0],
                [15.0, 15.0],
                [10.0, 15.0],
                [10.0, 10.0]
            ]
        );
        // After z the current point is the subpath start; m is relative to it and its
        // extra pairs are line-tos.
        assert_eq!(pl[1], vec![[11.0, 11.0], [13.0, 11.0], [13.0, 13.0]]);
    }

    #[test]
    fn compact_numbers_and_arc_flags() {
        let pl = parse_path("M0-1.5.5 0L1e1,2 a1 1 0 0110 0", 0.01).unwrap();
        assert_eq!(pl[0][0], [0.0, -1.5]);
        assert_eq!(pl[0][1], [0.5, 0.0]);
        assert_eq!(pl[0][2], [10.0, 2.0]);
        assert_eq!(*pl[0].last().unwrap(), [20.0, 2.0]);
    }

    #[test]
    fn smooth_curves_reflect_control_points() {
        // S after C reflects the second control point: a symmetric S-curve passes through
        // the midpoint.
        let pl = parse_path("M0 0 C 0 10 10 10 10 0 S 20 -10 20 0", 0.001).unwrap();
        let last = *pl[0].last().unwrap();
        assert_eq!(last, [20.0, 0.0]);
        assert!(pl[0].iter().any(|q| q[1] < -7.0), "the S half dips below");
    }

    #[test]
    fn errors_have_offsets() {
        let e = parse_path("M 0 0 L 1 x", 0.1).unwrap_err();
        assert_eq!(e.offset, 10);
        assert!(parse_path("L 0 0", 0.1).is_err());
        assert!(parse_path("M 0 0 A 1 1 0 2 0 5 5", 0.1)
            .unwrap_err()
            .message
            .contains("flag"));
        assert!(parse_path("M 0 0 K 1 1", 0.1)
            .unwrap_err()
            .message
            .contains("unknown"));
    }
}
