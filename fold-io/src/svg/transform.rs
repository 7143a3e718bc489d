//! SVG `transform` lists as 2D affine matrices, and the number lists of SVG attributes.

/// 2D affine transform `[a, b, c, d, e, f]` as SVG's `matrix(a b c d e f)`:
/// x' = a x + c y + e, y' = b x + d y + f.
pub(crate) type Affine = [f64; 6];
pub(crate) const IDENTITY: Affine = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];

pub(crate) fn mul(m: &Affine, n: &Affine) -> Affine {
    [
        m[0] * n[0] + m[2] * n[1],
        m[1] * n[0] + m[3] * n[1],
        m[0] * n[2] + m[2] * n[3],
        m[1] * n[2] + m[3] * n[3],
        m[0] * n[4] + m[2] * n[5] + m[4],
        m[1] * n[4] + m[3] * n[5] + m[5],
    ]
}

pub(crate) fn apply(m: &Affine, p: [f64; 2]) -> [f64; 2] {
    [
        m[0] * p[0] + m[2] * p[1] + m[4],
        m[1] * p[0] + m[3] * p[1] + m[5],
    ]
}

pub(crate) fn parse_numbers(s: &str) -> Option<Vec<f64>> {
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

pub(crate) fn parse_transform(s: &str) -> std::result::Result<Affine, String> {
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
